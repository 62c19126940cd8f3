"""One image message in, the tracker's messages out: the code path of node and track_bag.

The ``snake_tracker`` node publishes what :meth:`TrackingPipeline.track` returns, and
``track_bag`` writes it. With ``pairs`` the pipeline also measures the contact distances of
each frame (a :class:`ContactMonitor` fed the whole frame at once): the tracker then publishes
``/contacts`` itself, one hop fewer than the ``contact_monitor`` node, which feeds the
polygons it hears to the same class. No rclpy here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PolygonStamped
import numpy as np
from sensor_msgs.msg import CompressedImage, Image, JointState
from std_msgs.msg import Header

from grasp_common.polygon_wire import polygon_stamped_bytes
from grasp_common.stamps import stamp_to_ns
from grasp_vision_snakes.algorithm.contacts import ContactMonitor, parse_pairs
from grasp_vision_snakes.algorithm.greedy_backend import outline_distance_for
from grasp_vision_snakes.algorithm.tracker import (
    ObjectResult,
    ObjectSpec,
    SnakeTracker,
    TrackerParameters,
)
from grasp_vision_snakes.debug_image import draw_snakes
from grasp_vision_snakes.messages import (
    contacts_message,
    image_message_to_rgb,
    polygon_message,
    rgb_image_message,
    status_message,
)


@dataclass
class TrackedFrame:
    """The results of one frame, and its messages, all stamped with the image's header."""

    outlines: dict[str, np.ndarray]  # the published (N, 2) outline of each object not lost
    status: DiagnosticArray
    results: list[ObjectResult]
    rgb: np.ndarray  # the decoded frame, for the debug image
    contacts: JointState | None = None  # with ``pairs``: the frame's contact distances
    debug_image: Image | None = None
    process_seconds: float = 0.0  # decoding and tracking, not the debug image

    @property
    def header(self) -> Header:
        return self.status.header

    @cached_property
    def polygons(self) -> dict[str, PolygonStamped]:
        """One PolygonStamped per outline, made when first asked for: a controller in the
        process takes :attr:`outlines` and acts before the messages are made (about 0.3 ms for
        three objects: ``bench/loop_costs.py``)."""
        return {name: polygon_message(outline, self.header)
                for name, outline in self.outlines.items()}

    @cached_property
    def serialized_polygons(self) -> dict[str, bytes]:
        """:attr:`polygons` as the CDR bytes a publisher sends or a bag holds, written straight
        from the outlines: 0.20 ms of CPU a polygon published, against 0.54 ms for a message
        built from Point32 objects (``bench/loop_costs.py --parts polygon``)."""
        return {name: polygon_stamped_bytes(outline, self.header)
                for name, outline in self.outlines.items()}

    def make_debug_image(self) -> Image:
        """The frame with the snakes drawn, as an Image stamped like it (kept in ``debug_image``).

        Separate from :meth:`TrackingPipeline.track` so that a node can publish the polygons
        first: drawing and encoding the debug image takes a few ms the control loop need not wait.
        """
        if self.debug_image is None:
            self.debug_image = rgb_image_message(draw_snakes(self.rgb, self.results),
                                                 self.status.header)
        return self.debug_image


@dataclass
class TrackingPipeline:
    """``pairs``: None, no contacts; else the pairs ``"a|b"`` to measure (empty: every pair of
    the objects; ValueError for a pair of unknown objects, or fewer than two objects)."""

    objects: list[ObjectSpec]
    params: TrackerParameters = field(default_factory=TrackerParameters)
    pairs: list[str] | None = None

    def __post_init__(self) -> None:
        self.tracker = SnakeTracker(self.objects, self.params)
        self.contact_monitor: ContactMonitor | None = None
        if self.pairs is not None:
            names = [spec.name for spec in self.objects]
            if len(names) < 2:
                raise ValueError(f'contacts need two objects or more; tracking {names}')
            self.contact_monitor = ContactMonitor(
                parse_pairs(self.pairs, names),
                distance=outline_distance_for(self.params.greedy.kernel))

    def track(self, image: Image | CompressedImage, debug_image: bool = False) -> TrackedFrame:
        """Track one frame; raises ImageDecodeError (a ValueError) for an unusable image.

        With ``debug_image`` the frame's debug image is made too (see
        :meth:`TrackedFrame.make_debug_image`, which a node calls after publishing).
        """
        started = time.perf_counter()
        rgb = image_message_to_rgb(image)
        results = self.tracker.process(rgb)
        header = image.header
        outlines = {r.name: r.polygon for r in results if r.polygon is not None}
        frame = TrackedFrame(outlines, status_message(results, header), results, rgb)
        if self.contact_monitor is not None:
            for measured in self.contact_monitor.add_frame(stamp_to_ns(header.stamp), outlines):
                frame.contacts = contacts_message(measured, header)
        frame.process_seconds = time.perf_counter() - started
        if debug_image:
            frame.make_debug_image()
        return frame
