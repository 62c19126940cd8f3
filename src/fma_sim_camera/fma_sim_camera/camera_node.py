"""The `camera` node: the simulated world, a live camera or a recording, as a ROS camera.

``source`` picks where frames come from:

* ``sim``: steps :class:`~fma_sim_camera.world.World` at ``framerate`` (simulated time is
  frame count / framerate, so a run is deterministic whatever the wall clock does), with the
  pressures of ``/fma/state`` and the height of ``/arm/z_command``; publishes the true
  outline of every finger and object on ``/sim/ground_truth/<name>``.
* ``device``: a V4L2 device or OpenCV index, read by a capture thread that reopens it with
  back-off when it fails or is unplugged.
* ``file``: a video file or an image folder played at ``framerate``, optionally looping.

Every image goes out with a CameraInfo of the same stamp (and, in sim, the truth too).
This module only translates between ROS and the pure modules of the package.
"""

from __future__ import annotations

import array
from collections.abc import Callable
import math
import threading
import time
from typing import Any, ClassVar

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point32, PolygonStamped
import numpy as np
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64, Header
from std_srvs.srv import Trigger

from fma_sim_camera.device_source import DeviceSource, RateMeter
from fma_sim_camera.file_source import FileSource, SourceError
from fma_sim_camera.projection import default_intrinsics
from fma_sim_camera.scenario import ScenarioError
from fma_sim_camera.world import World
from grasp_common.chambers import CHAMBER_NAMES
from grasp_runtime import run_node

SOURCES = ('sim', 'device', 'file')
IMAGE_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_LAST)


def image_message(frame: np.ndarray, header: Header, reuse: Image | None = None) -> Image:
    """An rgb8 Image of an (H, W, 3) uint8 array (without cv_bridge).

    With ``reuse`` (a message this function made, already published: rclpy copies a
    message into its C form when publishing) the pixels are copied into that message's
    buffer and the message is returned: no new 900 KB buffers, whose page faults cost
    more than the copy. Otherwise the pixels are copied once into an ``array('B')``
    straight from the array's buffer; the generated setter stores it as it is when it
    checks fields, and copies it once more when it does not. (``array('B',
    frame.tobytes())`` made one copy more; a ``bytes`` value makes the checking setter
    test every byte, 60 ms a frame.)
    """
    frame = np.ascontiguousarray(frame, dtype=np.uint8)
    height, width = frame.shape[:2]
    pixels = frame.reshape(-1)
    if reuse is not None and len(reuse.data) == pixels.size:
        msg = reuse
        msg.header = header
        msg.height, msg.width, msg.step = height, width, width * 3
        memoryview(msg.data)[:] = pixels.data
        return msg
    msg = Image(header=header, height=height, width=width, encoding='rgb8', is_bigendian=0,
                step=width * 3)
    data = array.array('B')
    data.frombytes(pixels.data)
    msg.data = data
    return msg


def camera_info_message(k: np.ndarray, width: int, height: int, header: Header) -> CameraInfo:
    """A distortion-free pinhole CameraInfo with intrinsics ``k``."""
    p = np.hstack((k, np.zeros((3, 1))))
    return CameraInfo(header=header, width=width, height=height, distortion_model='plumb_bob',
                      d=[0.0] * 5, k=[float(v) for v in k.ravel()],
                      r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                      p=[float(v) for v in p.ravel()])


def polygon_message(polygon: np.ndarray, header: Header) -> PolygonStamped:
    msg = PolygonStamped(header=header)
    msg.polygon.points = [Point32(x=float(x), y=float(y), z=0.0) for x, y in polygon]
    return msg


class CameraNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__('camera', **kwargs)
        self._lock = threading.Lock()
        self._declare_parameters()
        self.image_pub = self.create_publisher(Image, 'camera/image_raw', IMAGE_QOS)
        self.info_pub = self.create_publisher(CameraInfo, 'camera/camera_info', 10)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._truth_pubs: dict[str, Any] = {}
        self._published = 0
        self._image_msg: Image | None = None
        self._publish_rate = RateMeter()
        self._problem = ''  # why no frames are coming, for /diagnostics
        self._timer = None
        self._world: World | None = None
        self._file: FileSource | None = None
        self._file_ended = False
        self._device: DeviceSource | None = None
        self._device_thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._pressures: dict[str, float] = {}
        self._z_target = 0.0
        self._pending_world: World | None = None
        self._diagnostic_ticks = 0

        source = self._value('source')
        if source == 'sim':
            self._start_sim()
        elif source == 'file':
            self._start_file()
        elif source == 'device':
            self._start_device()
        else:
            self._fail(f'source {source!r} is not one of {", ".join(SOURCES)}: publishing '
                       'nothing; restart with source:=sim, device or file')
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.create_timer(1.0, self._publish_diagnostics)

    # ------------------------------------------------------------------ parameters
    _DESCRIPTIONS: ClassVar[dict[str, tuple[Any, str, dict[str, Any]]]] = {
        'source': ('sim', 'where frames come from: sim, device or file', {'read_only': True}),
        'scenario': ('touch', 'sim: scenario name (touch, grasp_extract, slip) or YAML path', {}),
        'seed': (0, 'sim: 0 = the scenario as written, N > 0 = randomised variant N; also '
                 'seeds the sensor noise', {'integer': (0, 2**31 - 1)}),
        'video_device': ('/dev/video0', 'device: V4L2 path or OpenCV index ("0")',
                         {'read_only': True}),
        'file': ('', 'file: a video file or a folder of images', {'read_only': True}),
        'loop': (True, 'file: start again at the end', {}),
        'framerate': (30.0, 'frames per second (sim: simulation steps; device: requested; '
                      'file: playback)', {'float': (0.5, 240.0)}),
        'image_width': (640, 'sim: rendered width; device: requested width (px)',
                        {'integer': (16, 8192), 'read_only': True}),
        'image_height': (480, 'sim: rendered height; device: requested height (px)',
                         {'integer': (16, 8192), 'read_only': True}),
        'frame_id': ('camera_optical_frame', 'frame_id of images, camera info and polygons', {}),
        'publish_ground_truth': (True, 'sim: publish /sim/ground_truth/<object>', {}),
        'fourcc': ('', 'device: pixel format to request, such as MJPG or YUYV ("" = default)',
                   {'read_only': True}),
        'retry_initial': (0.5, 'device: first retry delay after a failure (s), doubling',
                          {'float': (0.05, 60.0), 'read_only': True}),
        'retry_max': (8.0, 'device: longest retry delay (s)',
                      {'float': (0.05, 600.0), 'read_only': True}),
    }

    def _declare_parameters(self) -> None:
        overrides = getattr(self, '_parameter_overrides', {})
        for name, (default, description, options) in self._DESCRIPTIONS.items():
            descriptor = ParameterDescriptor(description=description,
                                             read_only=options.get('read_only', False))
            if 'float' in options:
                low, high = options['float']
                descriptor.floating_point_range = [
                    FloatingPointRange(from_value=low, to_value=high, step=0.0)]
                # framerate:=30 on a command line is an integer: take it as 30.0.
                given = overrides.get(name)
                if given is not None and type(given.value) is int:
                    overrides[name] = Parameter(name, value=float(given.value))
            if 'integer' in options:
                low, high = options['integer']
                descriptor.integer_range = [IntegerRange(from_value=low, to_value=high, step=1)]
            given = overrides.get(name)
            problem = given is not None and self._parameter_problem(name, given.value)
            if problem:
                self.get_logger().error(f'parameter {name}: {problem}; using {default!r}')
            try:
                self.declare_parameter(name, default, descriptor, ignore_override=bool(problem))
            except (InvalidParameterTypeException, InvalidParameterValueException) as error:
                self.get_logger().error(f'parameter {name}: {error}; using {default!r}')
                self.declare_parameter(name, default, descriptor, ignore_override=True)

    def _value(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _parameter_problem(self, name: str, value: Any) -> str | None:
        if name == 'source' and value not in SOURCES:
            return None  # reported once by __init__, which then publishes nothing
        if name == 'frame_id' and not str(value).strip():
            return 'must not be empty'
        if name == 'fourcc' and value and len(value) != 4:
            return f'must have 4 characters (such as MJPG), got {value!r}'
        return None

    def _validate_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in parameters}
        for name, value in changes.items():
            problem = self._parameter_problem(name, value)
            if problem:
                return SetParametersResult(successful=False, reason=f'{name}: {problem}')
        if self._value('source') == 'sim' and ('scenario' in changes or 'seed' in changes):
            scenario = changes.get('scenario', self._value('scenario'))
            seed = changes.get('seed', self._value('seed'))
            try:
                self._pending_world = World.from_scenario(scenario, seed, self._image_size())
            except (ScenarioError, ValueError) as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list[Parameter]) -> None:
        names = {p.name for p in parameters}
        if self._pending_world is not None:
            with self._lock:
                self._set_world(self._pending_world)
                self._pending_world = None
            self.get_logger().info(f'now simulating {self._scenario_label()}')
        if 'framerate' in names and self._timer is not None:
            self._restart_timer(self._timer_callback)
        if 'loop' in names and self._file is not None:
            self._file.loop = bool(self._value('loop'))
            if self._file.loop and self._file_ended:
                self._file_ended = False

    def _image_size(self) -> tuple[int, int]:
        return (int(self._value('image_width')), int(self._value('image_height')))

    # ------------------------------------------------------------------ common
    def _fail(self, message: str) -> None:
        self._problem = message
        self.get_logger().error(message)

    def _header(self) -> Header:
        return Header(stamp=self.get_clock().now().to_msg(), frame_id=self._value('frame_id'))

    def _publish_frame(self, frame: np.ndarray, k: np.ndarray, header: Header) -> None:
        # One thread publishes (the timer, or the device's capture thread): one message
        # is reused for every frame.
        self._image_msg = image_message(frame, header, self._image_msg)
        self.image_pub.publish(self._image_msg)
        self.info_pub.publish(camera_info_message(k, frame.shape[1], frame.shape[0], header))
        self._published += 1
        self._publish_rate.tick(time.monotonic())

    def _restart_timer(self, callback: Callable[[], None]) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
        self._timer_callback = callback
        self._timer = self.create_timer(1.0 / float(self._value('framerate')), callback)

    # ------------------------------------------------------------------ sim
    def _start_sim(self) -> None:
        self.create_subscription(JointState, 'fma/state', self._on_state, 10)
        self.create_subscription(Float64, 'arm/z_command', self._on_z_command, 10)
        self.create_service(Trigger, 'sim/reset', self._on_reset)
        try:
            world = World.from_scenario(self._value('scenario'), self._value('seed'),
                                        self._image_size())
        except (ScenarioError, ValueError) as error:
            self._fail(f'{error}; no frames until `scenario` names a valid scenario')
        else:
            self._set_world(world)
            self.get_logger().info(f'simulating {self._scenario_label()} at '
                                   f'{self._value("framerate"):g} Hz')
        self._restart_timer(self._sim_tick)

    def _scenario_label(self) -> str:
        assert self._world is not None
        seed = self._world.scenario.seed
        variant = f' (variant {seed})' if seed else ''
        size = f'{self._world.projection.width}x{self._world.projection.height}'
        return f'scenario {self._world.scenario.name}{variant}, {size}'

    def _set_world(self, world: World) -> None:
        self._world = world
        self._problem = ''
        self._z_target = 0.0
        for name in world.tracked_names:
            if name not in self._truth_pubs:
                self._truth_pubs[name] = self.create_publisher(
                    PolygonStamped, f'sim/ground_truth/{name}', 10)

    def _on_state(self, msg: JointState) -> None:
        if len(msg.effort) != len(msg.name):
            self.get_logger().warning(
                f'/fma/state ignored: {len(msg.name)} names but {len(msg.effort)} effort values '
                '(effort must hold one pressure in Pa per name)', throttle_duration_sec=5.0)
            return
        pressures: dict[str, float] = {}
        unknown = []
        for name, value in zip(msg.name, msg.effort, strict=True):
            if name not in CHAMBER_NAMES:
                unknown.append(name)
                continue
            if not math.isfinite(value):
                self.get_logger().warning(f'/fma/state ignored: pressure of {name} is {value}',
                                       throttle_duration_sec=5.0)
                return
            pressures[name] = float(value)
        if unknown:
            self.get_logger().warning(f'/fma/state: unknown chamber names {unknown} ignored',
                                   throttle_duration_sec=5.0)
        with self._lock:
            self._pressures.update(pressures)

    def _on_z_command(self, msg: Float64) -> None:
        if not math.isfinite(msg.data):
            self.get_logger().warning(f'/arm/z_command ignored: {msg.data} is not finite',
                                   throttle_duration_sec=5.0)
            return
        with self._lock:
            self._z_target = float(msg.data)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            if self._world is None:
                response.success, response.message = False, self._problem or 'no world'
                return response
            self._world.reset()
            self._z_target = 0.0
        response.success, response.message = True, 'world back at its start'
        return response

    def _sim_tick(self) -> None:
        with self._lock:
            world = self._world
            if world is None:
                return
            frame = world.step(1.0 / float(self._value('framerate')), self._pressures,
                               self._z_target)
        header = self._header()
        self._publish_frame(frame.image, world.camera_matrix(), header)
        if self._value('publish_ground_truth'):
            for name, polygon in frame.truth.items():
                self._truth_pubs[name].publish(polygon_message(polygon, header))

    # ------------------------------------------------------------------ file
    def _start_file(self) -> None:
        try:
            self._file = FileSource(self._value('file'), bool(self._value('loop')))
        except SourceError as error:
            self._fail(f'{error}; publishing nothing')
            return
        kind = 'image folder' if self._file.is_folder else 'video'
        self.get_logger().info(f'playing {kind} {self._file.path} at '
                               f'{self._value("framerate"):g} fps'
                               f'{" in a loop" if self._file.loop else ""}')
        self._restart_timer(self._file_tick)

    def _file_tick(self) -> None:
        if self._file is None or self._file_ended:
            return
        frame = self._file.next_frame()
        if frame is None:
            self._file_ended = True
            self.get_logger().info(f'end of {self._file.path} (loop is off): no more frames')
            return
        self._publish_frame(frame, default_intrinsics(frame.shape[1], frame.shape[0]),
                            self._header())

    # ------------------------------------------------------------------ device
    def _start_device(self) -> None:
        width, height = self._image_size()
        try:
            self._device = DeviceSource(
                self._value('video_device'), width, height, float(self._value('framerate')),
                self._value('fourcc'), float(self._value('retry_initial')),
                float(self._value('retry_max')))
        except ValueError as error:
            self._fail(f'{error}; publishing nothing')
            return
        self._device_thread = threading.Thread(target=self._capture_loop, name='capture',
                                               daemon=True)
        self._device_thread.start()

    def _capture_loop(self) -> None:
        device = self._device
        assert device is not None
        while not self._stop.is_set():
            try:
                frame, events = device.poll()
                for event in events:
                    self._log_device_event(event.level, event.message)
                if frame is not None:
                    self._problem = ''
                    if not self._stop.is_set():
                        k = default_intrinsics(frame.shape[1], frame.shape[0])
                        self._publish_frame(frame, k, self._header())
                else:
                    self._stop.wait(min(0.1, max(device.seconds_until_retry(), 0.005)))
            except Exception as error:  # a driver fault must not end the capture
                self._problem = f'{device.name}: unexpected capture error: {error!r}'
                self.get_logger().error(self._problem, throttle_duration_sec=5.0)
                device.close()
                self._stop.wait(device.retry_max)
        device.close()

    def _log_device_event(self, level: str, message: str) -> None:
        # rclpy wants one severity per call site: one call per level.
        logger = self.get_logger()
        if level == 'error':
            self._problem = message
            logger.error(message)
        elif level == 'warn':
            logger.warning(message)
        elif level == 'info':
            logger.info(message)
        else:
            logger.debug(message)

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        self._diagnostic_ticks += 1
        source = self._value('source')
        requested = float(self._value('framerate'))
        achieved = self._publish_rate.rate(time.monotonic())
        values = {'source': source, 'frames_published': self._published,
                  'requested_rate': f'{requested:.2f}', 'achieved_rate': f'{achieved:.2f}'}
        status = DiagnosticStatus(name=f'{self.get_name()}: {source}', hardware_id=source)
        if self._problem:
            status.level, status.message = DiagnosticStatus.ERROR, self._problem
        elif self._file_ended:
            status.level, status.message = DiagnosticStatus.OK, 'end of file'
        elif self._published and achieved < 0.8 * requested:
            status.level = DiagnosticStatus.WARN
            status.message = f'{achieved:.1f} fps, below the requested {requested:g}'
        else:
            status.level, status.message = DiagnosticStatus.OK, f'{achieved:.1f} fps'
        if self._device is not None:
            device = self._device
            values.update(device=device.name, open=device.is_open, attempts=device.attempts,
                          failures=device.failures, losses=device.losses,
                          retry_in=f'{device.seconds_until_retry():.1f}',
                          last_error=device.last_error)
            if device.frame_size:
                values['frame_size'] = f'{device.frame_size[0]}x{device.frame_size[1]}'
            if device.is_open and self._diagnostic_ticks % 10 == 0:
                self.get_logger().info(f'{device.name}: {achieved:.1f} fps delivered '
                                       f'(asked {requested:g})')
        if self._world is not None:
            with self._lock:
                state = self._world.state()
            values.update(scenario=self._world.scenario.name, seed=self._world.scenario.seed,
                          sim_time=f'{state.time:.3f}', arm_z=f'{state.arm_z:.4f}',
                          arm_blocked=state.arm_blocked)
            for name, finger in state.fingers.items():
                contact = finger.contact
                values[f'{name}.contact'] = contact.obstacle or ''
                values[f'{name}.force_n'] = f'{contact.force:.3f}'
            for name, obj in state.free_objects.items():
                values[f'{name}.y'] = f'{obj.center_y:.4f}'
                values[f'{name}.held'] = obj.held
        if self._file is not None:
            values.update(file=str(self._file.path), loops=self._file.loops,
                          skipped=len(self._file.skipped))
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        self.diagnostics_pub.publish(DiagnosticArray(header=Header(
            stamp=self.get_clock().now().to_msg()), status=[status]))

    def destroy_node(self) -> None:
        self._stop.set()
        if self._device_thread is not None:
            self._device_thread.join(timeout=5.0)
        if self._file is not None:
            self._file.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    run_node(CameraNode, args)
