"""The DDS environment of every process here: discovery on this machine, the shared-memory
profile for camera frames, and a ``ROS_DOMAIN_ID`` no other run holds (no ROS here).

Each value is a default: what the user set wins. ``tools/env.sh`` sets the same values for
shells; the demo, the benchmarks and the test plugin call :func:`apply_dds_defaults` and
:func:`graph_domain` (or :func:`reserve_domain_id`). See docs/dds.md.

Two Fast DDS profiles are shipped in ``grasp_bringup/config``, chosen by one setting,
``GRASP_DDS_PROFILE``: ``single_host`` (the default, ``fastdds_shm.xml``: shared memory, UDP on
loopback only) and ``multi_host`` (``fastdds_multihost.xml``: shared memory within a host, UDP
between hosts, socket buffers for frames; docs/deployment.md). A profile file set by the user
(``FASTRTPS_DEFAULT_PROFILES_FILE`` or ``FASTDDS_DEFAULT_PROFILES_FILE``) wins over both.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, MutableMapping
import contextlib
import os
from pathlib import Path
import random
import xml.etree.ElementTree as ET

LOCALHOST = 'LOCALHOST'
#: The workspace's Fast DDS profiles, installed as share/<package>/config/<name>.
PROFILE_PACKAGE, PROFILE_NAME = 'grasp_bringup', 'fastdds_shm.xml'
#: The setting that chooses one of them, and its choices (the first is the default).
PROFILE_SETTING = 'GRASP_DDS_PROFILE'
PROFILES = {'single_host': PROFILE_NAME, 'multi_host': 'fastdds_multihost.xml'}
_DOMAINS = 100  # reserved from ids 1..100 (0 is the default every stray node uses)
_FASTDDS_XML = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'


def profile_name(env: Mapping[str, str] | None = None) -> str:
    """The file name of the profile ``GRASP_DDS_PROFILE`` chooses (``single_host`` when
    unset or empty); ValueError naming the choices for anything else."""
    env = os.environ if env is None else env
    choice = env.get(PROFILE_SETTING, '').strip() or next(iter(PROFILES))
    if choice not in PROFILES:
        raise ValueError(f'{PROFILE_SETTING}={choice!r}: choose one of {", ".join(PROFILES)}')
    return PROFILES[choice]


def installed_profile(env: MutableMapping[str, str] | None = None) -> Path | None:
    """The installed profile that ``GRASP_DDS_PROFILE`` chooses (from ``AMENT_PREFIX_PATH``),
    None if absent."""
    env = os.environ if env is None else env
    name = profile_name(env)
    for prefix in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        candidate = Path(prefix) / 'share' / PROFILE_PACKAGE / 'config' / name
        if prefix and candidate.is_file():
            return candidate
    return None


def without_shared_memory(profile_xml: str) -> str:
    """The same Fast DDS profile with its shared-memory transports removed (from the
    transport descriptors and from every participant's user transports).

    For processes that share ``/dev/shm`` but must not share memory: the two halves of the
    two-host test bed, network namespaces of one machine, whose every byte has to cross
    their network link. ValueError if no UDP transport is left.
    """
    ET.register_namespace('', _FASTDDS_XML.strip('{}'))
    root = ET.fromstring(profile_xml)
    removed: set[str] = set()
    for descriptors in root.iter(f'{_FASTDDS_XML}transport_descriptors'):
        for descriptor in list(descriptors):
            if (descriptor.findtext(f'{_FASTDDS_XML}type') or '').strip() == 'SHM':
                removed.add((descriptor.findtext(f'{_FASTDDS_XML}transport_id') or '').strip())
                descriptors.remove(descriptor)
    for transports in root.iter(f'{_FASTDDS_XML}userTransports'):
        for reference in list(transports):
            if (reference.text or '').strip() in removed:
                transports.remove(reference)
    kinds = [(t.text or '').strip() for t in root.iter(f'{_FASTDDS_XML}type')]
    if not any(kind.startswith('UDP') for kind in kinds):
        raise ValueError('the profile has no UDP transport besides shared memory')
    return ET.tostring(root, encoding='unicode', xml_declaration=True)


def apply_dds_defaults(env: MutableMapping[str, str], profile: Path | None = None) -> None:
    """Discovery on loopback, Fast DDS, and ``profile`` (default: the installed profile that
    ``GRASP_DDS_PROFILE`` chooses) unless the user set a profile file of their own."""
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
