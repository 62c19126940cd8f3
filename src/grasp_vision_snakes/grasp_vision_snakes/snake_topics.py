"""Which objects have a snake topic in the graph: what a contact monitor without pairs measures.

The tracker publishes each object's outline on ``<ns>/snakes/<object>``
(geometry_msgs/msg/PolygonStamped); beside them, under the same namespace, are
``snakes/status``, ``snakes/debug_image`` (other types) and ``snakes/<object>/init`` (one level
deeper). From the graph's topic names and types, and each topic's publisher count, this picks
the objects. No rclpy here: the node gives it ``get_topic_names_and_types()``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

from grasp_common.contact_pairs import valid_object_name

POLYGON_TYPE = 'geometry_msgs/msg/PolygonStamped'


def snake_objects(topics: Iterable[tuple[str, Sequence[str]]], namespace: str,
                  publishers: Callable[[str], int]) -> dict[str, str]:
    """Object name → topic of every PolygonStamped topic directly under ``namespace`` (the
    resolved ``snakes``: ``/snakes``, ``/left/snakes``) that someone publishes.

    ``publishers(topic)`` is its publisher count: a topic that only subscribers made (the
    supervisor's, or our own) is no snake.
    """
    prefix = namespace.rstrip('/') + '/'
    found = {}
    for topic, types in topics:
        name = topic[len(prefix):] if topic.startswith(prefix) else ''
        if '/' in name or not valid_object_name(name) or POLYGON_TYPE not in types:
            continue
        if publishers(topic) > 0:
            found[name] = topic
    return dict(sorted(found.items()))
