"""What the demo starts: the node graph of one scenario, as command lines (no ROS here).

One scenario is one graph: camera (sim), driver (sim), the vision and control nodes and
bag_record, each process started from its installed executable with the YAML files of the
packages (``share/<package>/config``). The vision and control nodes are one process,
``vision_control`` (snake tracker measuring the contacts, and supervisor: the fewest hops), or
with ``vision: separate`` three: snake_tracker, contact_monitor and supervisor. The scenario's
own file, ``grasp_bringup/config/<scenario>.yaml``, has a section for each node that differs per
scenario and is given to every node after its defaults. The launch file
(``launch/demo.launch.py``) starts the same graph from the same plan: the same command lines
(:meth:`ScenarioPlan.commands`), the same choices (:mod:`grasp_bringup.graph_options`) and the
same DDS environment (:func:`graph_environment`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from grasp_bringup.graph_options import DEFAULTS, GraphOptions
from grasp_common.dds import apply_dds_defaults, profile_name

SCENARIOS = ('touch', 'grasp_extract', 'slip')
DEFAULT_SCENARIOS = ('touch', 'grasp_extract')
TERMINAL_PHASES = ('done', 'failed', 'aborted')

# The topics of the experiment (ARCHITECTURE.md), recorded by bag_record, besides the camera
# frames. The tracker's debug image is not among them: it is the camera frame with the snakes
# drawn, both of which are recorded, and publishing it (900 KB a frame) costs the loop frames
# on a small machine. The report draws the same picture from the bag (``record_debug_image``
# records it live).
BASE_TOPICS = (
    '/camera/camera_info', '/snakes/status', '/contacts',
    '/fma/command', '/fma/state', '/diagnostics', '/arm/z_command',
    '/supervisor/phase', '/supervisor/status', '/rosout',
)
# The camera frames are recorded as the camera's JPEG stream (about 25 KB a frame, published
# only while someone subscribes): the raw frames (900 KB) made 800 MB a demo run. The loop
# itself (the tracker) takes the raw frames; ``record_raw`` records those instead.
RAW_CAMERA_TOPIC = '/camera/image_raw'
COMPRESSED_CAMERA_TOPIC = '/camera/image_raw/compressed'
DEBUG_IMAGE_TOPIC = '/snakes/debug_image'
# Seconds a stopping node has between SIGINT and SIGTERM, in the demo and in the launch file.
SIGINT_TIMEOUT_S = 8.0

# The graph is stopped in stages: the supervisor first (it sends zero set-points when it
# shuts down holding pressure), then the vision side and the camera, then the driver (it
# vents on shutdown), the recorder last so that the bag holds all of that.
STOP_STAGES = (('supervisor', 'vision_control'), ('snake_tracker', 'contact_monitor', 'camera'),
               ('driver',), ('bag_record',))
#: The SCHED_FIFO priority of each process with the ``realtime`` choice: the driver highest
#: (a vent on time-out never waits behind a frame), the recorder below the loop.
REALTIME_PRIORITIES = {'camera': 15, 'vision_control': 20, 'snake_tracker': 20,
                       'contact_monitor': 20, 'supervisor': 20, 'driver': 30, 'bag_record': 5}
#: How ``vision_control``'s command line scopes a parameter to its tracker node.
TRACKER_SCOPE = 'snake_tracker:'
#: The nodes whose start waits until the loop's inputs are recorded, and whose end ends a run.
SUPERVISING = ('supervisor', 'vision_control')

ShareOf = Callable[[str], Path]
ExecutableOf = Callable[[str, str], Path]


class PlanError(ValueError):
    """A scenario or option the demo cannot run (one clear message)."""


@dataclass(frozen=True)
class NodeSpec:
    """One process of the graph: ``lib/<package>/<executable> ARGS --ros-args ...``."""

    name: str
    package: str
    executable: str
    arguments: tuple[str, ...] = ()
    params_files: tuple[Path, ...] = ()
    parameters: Mapping[str, Any] = field(default_factory=dict)
    niceness: int = 0  # CPU priority below the loop's (the recorder)

    def ros_arguments(self) -> list[str]:
        return ros_arguments(self.parameters, self.params_files)

    def command(self, executable: Path) -> list[str]:
        """The command line that starts this node from ``executable`` (``nice -n N`` first
        when it runs nicer), as the demo and the launch file both start it."""
        nice = ['nice', '-n', str(self.niceness)] if self.niceness else []
        return [*nice, str(executable), *self.arguments, *self.ros_arguments()]


@dataclass(frozen=True)
class ScenarioPlan:
    scenario: str
    seed: int
    objects: tuple[str, ...]
    nodes: tuple[NodeSpec, ...]
    record_topics: tuple[str, ...]
    camera_topic: str  # the camera frames as recorded
    options: GraphOptions = DEFAULTS

    def node(self, name: str) -> NodeSpec:
        for spec in self.nodes:
            if spec.name == name:
                return spec
        raise KeyError(name)

    @property
    def vision_process(self) -> NodeSpec:
        """The process the tracker runs in: ``vision_control``, or ``snake_tracker``."""
        name = 'vision_control' if self.options.vision == 'one_process' else 'snake_tracker'
        return self.node(name)

    def tracker_parameters(self) -> dict[str, Any]:
        """The tracker's command-line parameters, in either graph (without the
        ``snake_tracker:`` scope ``vision_control`` gets them with)."""
        return {name.removeprefix(TRACKER_SCOPE): value
                for name, value in self.vision_process.parameters.items()
                if self.options.vision != 'one_process' or name.startswith(TRACKER_SCOPE)}

    def commands(self, executable_of: ExecutableOf) -> dict[str, list[str]]:
        """Every node's command line by name, in start order; ``executable_of(package,
        executable)`` is the installed file (``grasp_runtime.processes.installed_executable``)."""
        return {spec.name: spec.command(executable_of(spec.package, spec.executable))
                for spec in self.nodes}


def graph_environment(share_of: ShareOf, env: Mapping[str, str]) -> dict[str, str]:
    """The variables the graph's processes get on top of ``env``: discovery on this machine,
    Fast DDS and the workspace's profile for camera frames (the one ``GRASP_DDS_PROFILE``
    chooses: single_host, or multi_host for a graph split over hosts), each unless ``env``
    sets it already (docs/dds.md, docs/deployment.md). ValueError for an unknown choice
    (not read when ``env`` names a profile file: that wins)."""
    merged = dict(env)
    own_file = 'FASTRTPS_DEFAULT_PROFILES_FILE' in env or 'FASTDDS_DEFAULT_PROFILES_FILE' in env
    profile = None if own_file else share_of('grasp_bringup') / 'config' / profile_name(env)
    apply_dds_defaults(merged, profile)
    return {name: value for name, value in merged.items() if env.get(name) != value}


def parameter_value(value: Any) -> str:
    """A value as ``--ros-args -p name:=value`` parses it (YAML)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(parameter_value(v) for v in value) + ']'
    return repr(value)


def ros_arguments(parameters: Mapping[str, Any] | None = None,
                  params_files: Sequence[str | Path] = ()) -> list[str]:
    """The ``--ros-args`` part of a command line (params files first, then overrides)."""
    args: list[str] = []
    for params_file in params_files:
        args += ['--params-file', str(params_file)]
    for name, value in (parameters or {}).items():
        args += ['-p', f'{name}:={parameter_value(value)}']
    return ['--ros-args', *args] if args else []


def scenario_names(requested: str | None) -> tuple[str, ...]:
    """The scenarios to run: the named one, or the default sequence (touch, grasp_extract)."""
    if requested in (None, '', 'default'):
        return DEFAULT_SCENARIOS
    if requested == 'all':
        return SCENARIOS
    names = tuple(n.strip() for n in requested.split(',') if n.strip())
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown or not names:
        raise PlanError(f'unknown scenario {", ".join(unknown) or repr(requested)}: '
                        f'choose from {", ".join(SCENARIOS)}, all, or a comma list')
    return names


def tracked_objects(scenario: str, seed: int = 0) -> tuple[tuple[str, ...], dict]:
    """The parts the tracker follows and their colour ranges, from the simulated world.

    A randomised variant (seed > 0) shifts the hues, so the ranges of the scenario file
    (seed 0) are recomputed from the same scenario the camera renders.
    """
    from fma_sim_camera.world import scenario_variant

    variant = scenario_variant(scenario, seed)
    return tuple(variant.tracked_names), variant.color_ranges()


def initial_outlines(scenario: str, seed: int = 0) -> dict[str, list[float]]:
    """Each tracked part's outline at rest, flat ``[x0, y0, x1, y1, ...]`` pixels (0.01 px).

    What a user gives the tracker on a real scene (its ``<object>.polygon``): the realistic
    look has no colour the user could name, so the tracker learns each part's appearance
    inside its outline on the first frame.
    """
    from fma_sim_camera.world import World

    truth = World.from_scenario(scenario, seed).truth()
    return {name: [round(float(v), 2) for v in polygon.reshape(-1)]
            for name, polygon in truth.items()}


def build_plan(scenario: str, seed: int, share_of: ShareOf, bag_dir: Path,
               options: GraphOptions = DEFAULTS) -> ScenarioPlan:
    """The graph of one scenario; ``share_of(package)`` is its ``share/<package>`` dir."""
    if scenario not in SCENARIOS:
        raise PlanError(f'unknown scenario {scenario!r}: choose from {", ".join(SCENARIOS)}')
    if seed < 0:
        raise PlanError(f'--seed {seed}: must be 0 (as written) or a positive variant number')

    def config(package: str, name: str) -> Path:
        path = share_of(package) / 'config' / name
        if not path.is_file():
            raise PlanError(f'{path}: missing (is {package} built and installed?)')
        return path

    scenario_file = config('grasp_bringup', f'{scenario}.yaml')
    objects, colour_ranges = tracked_objects(scenario, seed)
    camera_parameters: dict[str, Any] = {'seed': seed, 'look': options.look}
    tracker_parameters: dict[str, Any] = {'publish_debug_image': options.record_debug_image}
    if options.look == 'realistic':
        # The outline, not the colour: the default model for a polygon alone is the histogram
        # one, and the scenario file's colour ranges would choose the paper's HSV box.
        for name, outline in initial_outlines(scenario, seed).items():
            tracker_parameters[f'{name}.polygon'] = outline
            tracker_parameters[f'{name}.appearance'] = 'histogram'
    elif seed:
        tracker_parameters.update(
            {f'{name}.color_range': list(colour_ranges[name]) for name in objects})
    recorder_priority = options.recorder_priority or (
        REALTIME_PRIORITIES['bag_record'] if options.realtime else 0)
    camera_topic = RAW_CAMERA_TOPIC if options.record_raw else COMPRESSED_CAMERA_TOPIC
    topics = [camera_topic, *BASE_TOPICS,
              *(f'/snakes/{name}' for name in objects),
              *(f'/sim/ground_truth/{name}' for name in objects)]
    if options.record_debug_image:
        topics.append(DEBUG_IMAGE_TOPIC)
    nodes: tuple[NodeSpec, ...] = (
        NodeSpec('bag_record', 'grasp_bags', 'bag_record',
                 arguments=(*topics, '--output', str(bag_dir),
                            '--compression', options.compression,
                            *(('--realtime-priority', str(recorder_priority))
                              if recorder_priority else ())),
                 niceness=options.recorder_nice),
        NodeSpec('camera', 'fma_sim_camera', 'camera',
                 params_files=(config('fma_sim_camera', 'camera.yaml'), scenario_file),
                 parameters=camera_parameters),
        NodeSpec('driver', 'fma_gripper_driver', 'driver',
                 params_files=(config('fma_gripper_driver', 'driver.yaml'), scenario_file),
                 parameters={'backend': 'sim'}),
    )
    tracker_files = (config('grasp_vision_snakes', 'snake_tracker.yaml'), scenario_file)
    supervisor_files = (config('grasp_supervisor', 'supervisor.yaml'),
                        config('grasp_supervisor', f'{scenario}.yaml'), scenario_file)
    if options.vision == 'one_process':
        # Each file's sections name their node; the tracker's overrides are scoped to it
        # (``-p snake_tracker:name:=value``), as a plain ``-p`` would reach both nodes.
        nodes += (NodeSpec(
            'vision_control', 'grasp_bringup', 'vision_control',
            params_files=(tracker_files[0], *supervisor_files),
            parameters={f'{TRACKER_SCOPE}{k}': v for k, v in tracker_parameters.items()}),)
    else:
        nodes += (
            NodeSpec('snake_tracker', 'grasp_vision_snakes', 'snake_tracker',
                     params_files=tracker_files, parameters=tracker_parameters),
            NodeSpec('contact_monitor', 'grasp_vision_snakes', 'contact_monitor',
                     params_files=(config('grasp_vision_snakes', 'contact_monitor.yaml'),
                                   scenario_file)),
            NodeSpec('supervisor', 'grasp_supervisor', 'supervisor',
                     params_files=supervisor_files),
        )
    if options.realtime:  # a plain -p: every node of the process
        nodes = tuple(spec if spec.name == 'bag_record' else dataclasses.replace(
            spec, parameters={**spec.parameters,
                              'realtime_priority': REALTIME_PRIORITIES[spec.name]})
            for spec in nodes)
    return ScenarioPlan(scenario, seed, objects, nodes, tuple(topics), camera_topic, options)
