"""The demo's graph on a ROS 2 install: one scenario, every node its own process.

    ros2 launch grasp_bringup demo.launch.py scenario:=grasp_extract seed:=0 \
        record:=true bag:=runs/launch-grasp_extract compression:=lz4

Starts what ``demo`` starts, from the same plan (``grasp_bringup.plan``): the same command
lines (executables, arguments, parameter files and parameters), the same choices with the same
defaults (``grasp_bringup.graph_options``: ``compression``, ``recorder_nice``, ``record_raw``,
``look``, ``record_debug_image``) and the same DDS environment: camera (sim), driver (sim),
snake_tracker, contact_monitor, supervisor and, with ``record:=true``, bag_record into
``bag``. The supervisor starts by itself (autostart); watch ``ros2 topic echo
/supervisor/phase``. When it ends (done, failed or aborted) the graph keeps holding; Ctrl-C
stops every node (launch sends SIGINT, the driver vents, the recorder closes its bag).
``report BAG`` then makes the report. ``demo`` does all of this in one command, stops the
nodes in stages, and also runs without ``launch`` (which PyPI does not have).
"""

from __future__ import annotations

from datetime import datetime
import os
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, LogInfo, OpaqueFunction
from launch.substitutions import LaunchConfiguration

from grasp_bringup.graph_options import CHOICES, TRUE_WORDS, parse_options
from grasp_bringup.plan import SCENARIOS, SIGINT_TIMEOUT_S, build_plan, graph_environment
from grasp_runtime.processes import installed_executable


def _share_of(package: str) -> Path:
    return Path(get_package_share_directory(package))


def _graph(context):
    def value(name: str) -> str:
        return LaunchConfiguration(name).perform(context)

    scenario = value('scenario')
    seed = int(value('seed') or 0)
    record = value('record').strip().lower() in TRUE_WORDS
    options = parse_options({choice.name: value(choice.name) for choice in CHOICES})
    bag = value('bag') or str(
        Path('runs') / f'launch-{datetime.now():%Y%m%d-%H%M%S}-{scenario}' / 'bag')
    plan = build_plan(scenario, seed, _share_of, Path(bag), options)
    environment = graph_environment(_share_of, os.environ)
    actions = [LogInfo(msg=f'demo graph: {scenario} (seed {seed}), objects '
                           f'{", ".join(plan.objects)}'
                           + (f', recording {plan.camera_topic} and the rest to {bag} '
                              f'({options.compression})' if record else ''))]
    for name, command in plan.commands(installed_executable).items():
        if name == 'bag_record':
            if not record:
                continue
            Path(bag).parent.mkdir(parents=True, exist_ok=True)
        actions.append(ExecuteProcess(cmd=command, name=name, output='screen',
                                      additional_env=environment,
                                      sigterm_timeout=str(SIGINT_TIMEOUT_S)))
    return actions


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument('scenario', default_value='touch',
                              description=f'one of {", ".join(SCENARIOS)}'),
        DeclareLaunchArgument('seed', default_value='0',
                              description='0: as written; N > 0: randomised variant N'),
        DeclareLaunchArgument('record', default_value='true',
                              description='record the experiment with bag_record'),
        DeclareLaunchArgument('bag', default_value='',
                              description='bag directory '
                                          '(default runs/launch-<time>-<scenario>/bag)'),
        *(DeclareLaunchArgument(choice.name, default_value=choice.default,
                                description=choice.description,
                                **({'choices': list(choice.values)} if choice.values else {}))
          for choice in CHOICES),
        OpaqueFunction(function=_graph),
    ])
