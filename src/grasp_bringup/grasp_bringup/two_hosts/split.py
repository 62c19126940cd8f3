"""The graph split between the robot's computer and a workstation (no ROS here).

The robot keeps what hangs off its hardware and what must stay safe on its own: the camera
and the valve-board driver (with the board, or its emulator, on the serial line). The
workstation takes what needs CPU and can fail without leaving anything inflated: the snake
tracker, the contact monitor and the supervisor. Between them go the camera frames (JPEG:
``image_transport: compressed``), ``/fma/state`` and the driver's ``/diagnostics`` one way,
``/fma/command``, ``/arm/z_command`` and the supervisor's services the other
(docs/deployment.md).

:func:`split_plan` takes the demo's plan of a scenario (:func:`grasp_bringup.plan.build_plan`:
the same nodes, parameter files and command lines) and says which host runs which node;
:func:`host_environment` is the DDS environment of each side.
"""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
from pathlib import Path
from typing import Any

from grasp_bringup.plan import NodeSpec, ScenarioPlan

ROBOT = 'robot'
WORKSTATION = 'workstation'
#: Node (the plan's name) → host.
PLACEMENT = {
    'camera': ROBOT,
    'driver': ROBOT,
    'snake_tracker': WORKSTATION,
    'contact_monitor': WORKSTATION,
    'supervisor': WORKSTATION,
}
IMAGE_TRANSPORTS = ('compressed', 'raw')
#: The discovery set-ups the test bed can run: the one the deployment uses, and LOCALHOST
#: with static peers, kept to measure why it is not (every frame crossed the link twice).
DISCOVERY = {
    'subnet': 'SUBNET',
    'localhost': 'LOCALHOST',
}


def split_plan(plan: ScenarioPlan, image_transport: str = 'compressed',
               board_port: str | None = None,
               overrides: Mapping[str, Mapping[str, Any]] | None = None,
               ) -> dict[str, list[NodeSpec]]:
    """The plan's nodes by host, in start order: the recorder left out (the test bed
    measures on the robot side itself), the tracker on ``image_transport``, the driver on the
    serial backend at ``board_port`` (a pty, or a real board's device) when given, and each
    node's ``overrides`` (parameters) on top."""
    if image_transport not in IMAGE_TRANSPORTS:
        raise ValueError(f'image_transport {image_transport!r}: choose one of '
                         f'{", ".join(IMAGE_TRANSPORTS)}')
    hosts: dict[str, list[NodeSpec]] = {ROBOT: [], WORKSTATION: []}
    for spec in plan.nodes:
        if spec.name not in PLACEMENT:
            continue
        parameters = dict(spec.parameters)
        if spec.name == 'snake_tracker':
            parameters['image_transport'] = image_transport
        if spec.name == 'driver' and board_port is not None:
            parameters.update({'backend': 'serial', 'port': board_port})
        parameters.update((overrides or {}).get(spec.name, {}))
        hosts[PLACEMENT[spec.name]].append(dataclasses.replace(spec, parameters=parameters))
    return hosts


def host_environment(base: Mapping[str, str], peer_address: str, profile: Path,
                     domain_id: int, discovery: str = 'subnet') -> dict[str, str]:
    """The environment of one host's processes: ``base`` with discovery of this host's
    processes and of the peer (``ROS_STATIC_PEERS``), the Fast DDS ``profile`` and the
    domain. ``discovery`` ``subnet``: multicast on the host's networks plus the static peer
    (the deployment's set-up); ``localhost``: only the static peer beyond this host."""
    if discovery not in DISCOVERY:
        raise ValueError(f'discovery {discovery!r}: choose one of {", ".join(DISCOVERY)}')
    env = {k: v for k, v in base.items() if k != 'ROS_LOCALHOST_ONLY'}
    env.update({
        'ROS_DOMAIN_ID': str(domain_id),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': DISCOVERY[discovery],
        'ROS_STATIC_PEERS': peer_address,
        'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp',
        'FASTRTPS_DEFAULT_PROFILES_FILE': str(profile),
        'FASTDDS_DEFAULT_PROFILES_FILE': str(profile),
    })
    return env
