"""The environment the demo's processes share: DDS kept on this machine, a free domain.

Each value is a default: what the user set wins. Discovery stays on loopback
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), camera frames use the workspace's Fast DDS
shared-memory profile (docs/dds.md), and the graph gets a ``ROS_DOMAIN_ID`` that no other
run on this machine holds (``domain_coordinator``) unless ``ROS_DOMAIN_ID`` is set.
"""

from __future__ import annotations

from collections.abc import Iterator, MutableMapping
import contextlib
import os
from pathlib import Path
import random


def apply_dds_defaults(env: MutableMapping[str, str], profile: Path | None) -> None:
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    if (profile is not None and 'FASTRTPS_DEFAULT_PROFILES_FILE' not in env
            and 'FASTDDS_DEFAULT_PROFILES_FILE' not in env):
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)
        env['FASTDDS_DEFAULT_PROFILES_FILE'] = str(profile)


@contextlib.contextmanager
def domain_id(env: MutableMapping[str, str] | None = None) -> Iterator[int]:
    """The domain of the graph, held for the duration of the ``with`` block.

    ``ROS_DOMAIN_ID`` when it is set (the user's choice); otherwise one reserved with
    ``domain_coordinator`` (it holds a local port per id, so parallel runs never share a
    domain) and written into ``env``.
    """
    env = os.environ if env is None else env
    given = env.get('ROS_DOMAIN_ID', '').strip()
    if given:
        try:
            value = int(given)
        except ValueError:
            raise ValueError(f'ROS_DOMAIN_ID={given!r} is not a number') from None
        yield value
        return
    from domain_coordinator import domain_id as reserve

    start = random.randrange(100)
    offsets = iter(range(100))

    def selector() -> int:
        return (start + next(offsets)) % 100 + 1

    with reserve(selector) as reserved:
        env['ROS_DOMAIN_ID'] = str(reserved)
        try:
            yield reserved
        finally:
            env.pop('ROS_DOMAIN_ID', None)
