"""The DDS environment of every process here: discovery on this machine, the shared-memory
profile for camera frames, and a ``ROS_DOMAIN_ID`` no other run holds (no ROS here).

Each value is a default: what the user set wins. ``tools/env.sh`` sets the same values for
shells; the demo, the benchmarks and the test plugin call :func:`apply_dds_defaults` and
:func:`graph_domain` (or :func:`reserve_domain_id`). See docs/dds.md.
"""

from __future__ import annotations

from collections.abc import Iterator, MutableMapping
import contextlib
import os
from pathlib import Path
import random

LOCALHOST = 'LOCALHOST'
#: The workspace's Fast DDS profile, installed as share/<package>/config/<name>.
PROFILE_PACKAGE, PROFILE_NAME = 'grasp_bringup', 'fastdds_shm.xml'
_DOMAINS = 100  # reserved from ids 1..100 (0 is the default every stray node uses)


def installed_profile(env: MutableMapping[str, str] | None = None) -> Path | None:
    """The installed shared-memory profile (from ``AMENT_PREFIX_PATH``), None if absent."""
    env = os.environ if env is None else env
    for prefix in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        candidate = Path(prefix) / 'share' / PROFILE_PACKAGE / 'config' / PROFILE_NAME
        if prefix and candidate.is_file():
            return candidate
    return None


def apply_dds_defaults(env: MutableMapping[str, str], profile: Path | None = None) -> None:
    """Discovery on loopback, Fast DDS, and ``profile`` (default: :func:`installed_profile`)
    unless the user set a profile of their own."""
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', LOCALHOST)
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    if 'FASTRTPS_DEFAULT_PROFILES_FILE' in env or 'FASTDDS_DEFAULT_PROFILES_FILE' in env:
        return
    profile = installed_profile(env) if profile is None else profile
    if profile is not None:
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)
        env['FASTDDS_DEFAULT_PROFILES_FILE'] = str(profile)


@contextlib.contextmanager
def reserve_domain_id() -> Iterator[int]:
    """A ROS domain id that no other run on this machine holds, for the ``with`` block.

    ``domain_coordinator`` holds a local port per id while the context is open, so test
    sessions, demos and benchmarks running in parallel never share a domain. The ids are
    tried from a random start so that parallel starts rarely race for the same one.
    """
    from domain_coordinator import domain_id

    start = random.randrange(_DOMAINS)
    offsets = iter(range(_DOMAINS))

    def selector() -> int:
        return (start + next(offsets)) % _DOMAINS + 1

    with domain_id(selector) as reserved:
        yield reserved


@contextlib.contextmanager
def graph_domain(env: MutableMapping[str, str] | None = None) -> Iterator[int]:
    """The domain of a graph, held for the ``with`` block: ``ROS_DOMAIN_ID`` when the user
    set it, else one from :func:`reserve_domain_id`, written into ``env`` meanwhile."""
    env = os.environ if env is None else env
    given = env.get('ROS_DOMAIN_ID', '').strip()
    if given:
        try:
            value = int(given)
        except ValueError:
            raise ValueError(f'ROS_DOMAIN_ID={given!r} is not a number') from None
        yield value
        return
    with reserve_domain_id() as reserved:
        env['ROS_DOMAIN_ID'] = str(reserved)
        try:
            yield reserved
        finally:
            env.pop('ROS_DOMAIN_ID', None)
