"""The demo's graph on a ROS 2 install: one scenario, every node its own process.

    ros2 launch grasp_bringup demo.launch.py scenario:=grasp_extract seed:=0 \
        record:=true bag:=runs/launch-grasp_extract

Starts what ``demo`` starts, from the same plan (``grasp_bringup.plan``) and the same YAML
files: camera (sim), driver (sim), snake_tracker, contact_monitor, supervisor and, with
``record:=true``, bag_record into ``bag``. The supervisor starts by itself (autostart);
watch ``ros2 topic echo /supervisor/phase``. When it ends (done, failed or aborted) the
graph keeps holding; Ctrl-C stops every node (launch sends SIGINT, the driver vents, the
recorder closes its bag). ``report BAG`` then makes the report. ``demo`` does all of this
in one command and also runs without ``launch`` (which PyPI does not have).
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from grasp_bringup.plan import SCENARIOS, build_plan


def _truthy(text: str) -> bool:
    return text.strip().lower() in ('1', 'true', 'yes', 'on')


def _graph(context):
    scenario = LaunchConfiguration('scenario').perform(context)
    seed = int(LaunchConfiguration('seed').perform(context) or 0)
    record = _truthy(LaunchConfiguration('record').perform(context))
    debug_image = _truthy(LaunchConfiguration('record_debug_image').perform(context))
    bag = LaunchConfiguration('bag').perform(context) or str(
        Path('runs') / f'launch-{datetime.now():%Y%m%d-%H%M%S}-{scenario}' / 'bag')
    plan = build_plan(scenario, seed, lambda package: Path(get_package_share_directory(package)),
                      Path(bag), debug_image)
    actions = [LogInfo(msg=f'demo graph: {scenario} (seed {seed}), objects '
                           f'{", ".join(plan.objects)}' + (f', recording to {bag}' if record
                                                          else ''))]
    for spec in plan.nodes:
        if spec.name == 'bag_record':
            if record:
                Path(bag).parent.mkdir(parents=True, exist_ok=True)
                actions.append(Node(package=spec.package, executable=spec.executable,
                                    arguments=list(spec.arguments), output='screen'))
            continue
        parameters = [str(path) for path in spec.params_files]
        if spec.parameters:
            parameters.append(dict(spec.parameters))
        actions.append(Node(package=spec.package, executable=spec.executable,
                            name=spec.name, parameters=parameters, output='screen'))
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
        DeclareLaunchArgument('record_debug_image', default_value='false',
                              description='also publish and record /snakes/debug_image'),
        OpaqueFunction(function=_graph),
    ])
