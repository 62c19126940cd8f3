"""Environment of a test session: DDS kept on this machine, a private domain id."""

from __future__ import annotations

from collections.abc import MutableMapping
import contextlib
import os
from pathlib import Path
import random

LOCALHOST = 'LOCALHOST'


def default_fastdds_profile() -> Path | None:
    """The workspace's Fast DDS shared-memory profile, installed by grasp_bringup."""
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        candidate = Path(prefix) / 'share' / 'grasp_bringup' / 'config' / 'fastdds_shm.xml'
        if prefix and candidate.is_file():
            return candidate
    return None


def apply_dds_defaults(env: MutableMapping[str, str]) -> None:
    """Set the DDS defaults of the workspace in ``env`` where the user has not set them.

    Discovery stays on loopback, and large frames use the shared-memory profile
    (see docs/dds.md).
    """
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', LOCALHOST)
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    if 'FASTRTPS_DEFAULT_PROFILES_FILE' not in env and 'FASTDDS_DEFAULT_PROFILES_FILE' not in env:
        profile = default_fastdds_profile()
        if profile is not None:
            env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)
            env['FASTDDS_DEFAULT_PROFILES_FILE'] = str(profile)


@contextlib.contextmanager
def reserved_domain_id():
    """Reserve a ROS domain id that no other test run on this machine holds.

    ``domain_coordinator`` holds a local port per domain id for as long as the context is
    open, so two test sessions running in parallel never share a domain.
    """
    from domain_coordinator import domain_id

    start = random.randrange(100)
    offsets = iter(range(100))

    def selector() -> int:
        return (start + next(offsets)) % 100 + 1

    with domain_id(selector) as reserved:
        yield reserved
