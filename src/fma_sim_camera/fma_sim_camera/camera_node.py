"""The `camera` node: the simulated world, a live camera or a recording, as a ROS camera.

``source`` picks the :class:`~fma_sim_camera.frame_source.FrameSource`:

* ``sim`` (:mod:`~fma_sim_camera.sim_source`): the world, stepped at ``framerate``, with the
  pressures of ``/fma/state`` and the height of ``/arm/z_command``; it also publishes the true
  outline of every finger and object on ``/sim/ground_truth/<name>``.
* ``device`` (:mod:`~fma_sim_camera.device_source`): a V4L2 device or OpenCV index, read by
  its own capture thread that reopens it with back-off when it fails or is unplugged.
* ``file`` (:mod:`~fma_sim_camera.file_source`): a video file or an image folder played at
  ``framerate``, optionally looping.

Every image goes out with a CameraInfo of the same stamp (and, in sim, the truth too): the
simulator's exact projection, or for a device or file the calibration of ``camera_info_url``
(without one an approximate K, which ``/diagnostics`` says). While anyone subscribes to
``camera/image_raw/compressed`` (the demo's recorder) each frame also goes out there as JPEG,
after the raw frame, its info and truth, as image_transport's ``compressed`` transport does.
This module only declares the parameters, publishes what the source yields and serves the
simulator's subscriptions and service; the sources hold the logic, without ROS.

Time: the frame timer, the stamps, ``/diagnostics`` and the achieved rate it reports all run
on the node's ROS clock, which follows ``use_sim_time`` (a replay at half speed is 30 fps of
sim time, not a camera that is too slow). A device's reconnection back-off runs on steady
time in its capture thread: it is about the hardware. A paced source's tick that comes a
period or more late also makes the frame whose tick rcl skipped, as a camera's buffers keep
it (:mod:`~fma_sim_camera.frame_pacer`); ``/diagnostics`` counts those (``frames_caught_up``)
and the ones a longer stall lost (``frames_lost_late``).
"""

from __future__ import annotations

from collections.abc import Mapping
import math
from typing import Any

import cv2
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PolygonStamped
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, JointState
from std_msgs.msg import Float64, Header
from std_srvs.srv import Trigger

from fma_sim_camera.device_source import DeviceSource
from fma_sim_camera.diagnostics import summarize
from fma_sim_camera.file_source import FileSource
from fma_sim_camera.frame_pacer import FramePacer
from fma_sim_camera.frame_source import (
    FrameSource,
    SourceError,
    SourceEvent,
    SourceFrame,
    UnavailableSource,
)
from fma_sim_camera.messages import (
    calibration_message,
    compressed_image_message,
    image_message,
)
from fma_sim_camera.rate_meter import RateMeter
from fma_sim_camera.scenario import LOOKS, ScenarioError
from fma_sim_camera.sim_source import SimSource, load_world
from fma_sim_camera.world import World
from grasp_common.chambers import CHAMBER_NAMES
from grasp_common.polygon_wire import polygon_stamped_bytes
from grasp_runtime import qos, run_node
from grasp_runtime.node_parameters import NodeParameters
from grasp_runtime.parameter_spec import ParameterSpec
from grasp_runtime.priority import priority_specs

SOURCES = ('sim', 'device', 'file')
_LEVELS = {'ok': DiagnosticStatus.OK, 'warn': DiagnosticStatus.WARN,
           'error': DiagnosticStatus.ERROR}

def _fourcc_rule(value: str) -> str | None:
    return None if not value or len(value) == 4 else \
        f'must have 4 characters (such as MJPG), got {value!r}'


PARAMETERS: tuple[ParameterSpec, ...] = (
    *priority_specs(-5),
    ParameterSpec('source', 'sim', 'where frames come from: sim, device or file',
                  read_only=True),
    ParameterSpec('scenario', 'touch', 'sim: scenario name (touch, grasp_extract, slip) or '
                  'YAML path'),
    ParameterSpec('seed', 0, 'sim: 0 = the scenario as written, N > 0 = randomised variant N; '
                  'also seeds the sensor noise', 0, 2**31 - 1),
    ParameterSpec('look', '', "sim: flat (uniform colours, the paper's scene) or realistic "
                  "(textures, light, shadows, clutter, a real sensor); '' = the scenario's own",
                  choices=('', *LOOKS)),
    ParameterSpec('video_device', '/dev/video0', 'device: V4L2 path or OpenCV index ("0")',
                  read_only=True),
    ParameterSpec('file', '', 'file: a video file or a folder of images', read_only=True),
    ParameterSpec('loop', True, 'file: start again at the end'),
    ParameterSpec('framerate', 30.0, 'frames per second (sim: simulation steps; device: '
                  'requested; file: playback)', 0.5, 240.0),
    ParameterSpec('image_width', 640, 'sim: rendered width; device: requested width (px)',
                  16, 8192, read_only=True),
    ParameterSpec('image_height', 480, 'sim: rendered height; device: requested height (px)',
                  16, 8192, read_only=True),
    ParameterSpec('frame_id', 'camera_optical_frame', 'frame_id of images, camera info and '
                  'polygons', rule=lambda v: None if v.strip() else 'must not be empty'),
    ParameterSpec('publish_ground_truth', True, 'sim: publish /sim/ground_truth/<object>'),
    ParameterSpec('jpeg_quality', 90, 'JPEG quality of camera/image_raw/compressed (encoded '
                  'only while someone subscribes)', 1, 100),
    ParameterSpec('fourcc', '', 'device: pixel format to request, such as MJPG or YUYV '
                  '("" = default)', read_only=True, rule=_fourcc_rule),
    ParameterSpec('retry_initial', 0.5, 'device: first retry delay after a failure (s), '
                  'doubling', 0.05, 60.0, read_only=True),
    ParameterSpec('retry_max', 8.0, 'device: longest retry delay (s)', 0.05, 600.0,
                  read_only=True),
    ParameterSpec('camera_info_url', '', 'device, file: the camera calibration YAML, as '
                  'file:///abs/path.yaml, package://<pkg>/<path> or a path ("" = none: an '
                  'approximate K from the image size)', read_only=True),
)


class CameraNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__('camera', **kwargs)
        self._pending_world: World | None = None
        self.parameters = NodeParameters(self, PARAMETERS, refuse=self._refuse,
                                         apply=self._apply_parameters)
        self.image_pub = self.create_publisher(Image, 'camera/image_raw', qos.IMAGES)
        self.compressed_pub = self.create_publisher(CompressedImage,
                                                    'camera/image_raw/compressed', qos.IMAGES)
        self._compress_failed = False
        self.info_pub = self.create_publisher(CameraInfo, 'camera/camera_info', 10)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._truth_pubs: dict[str, Any] = {}
        self._published = 0
        self._image_msg: Image | None = None
        self._publish_rate = RateMeter()
        self._timer = None
        self._pacer = FramePacer(1.0 / float(self._value('framerate')))
        self._diagnostic_ticks = 0

        self._source = self._make_source(self._value('source'))
        if isinstance(self._source, SimSource):
            self.create_subscription(JointState, 'fma/state', self._on_state, 10)
            self.create_subscription(Float64, 'arm/z_command', self._on_z_command, 10)
            self.create_service(Trigger, 'sim/reset', self._on_reset)
            self._add_truth_publishers(self._source.tracked_names)
        self._source.start(self._publish, self._log)
        if self._source.paced:
            self._restart_timer()
        self.create_timer(1.0, self._publish_diagnostics)

    def _make_source(self, kind: str) -> FrameSource:
        """The source ``kind`` names; one that cannot be made publishes nothing, says why."""
        framerate = float(self._value('framerate'))
        if kind == 'sim':  # a bad scenario is the source's problem until a good one is set
            return SimSource(self._value('scenario'), self._value('seed'), self._image_size(),
                             framerate, self._value('look'))
        try:
            if kind == 'file':
                return FileSource(self._value('file'), bool(self._value('loop')), framerate,
                                  self._value('camera_info_url'))
            if kind == 'device':
                width, height = self._image_size()
                return DeviceSource(
                    self._value('video_device'), width, height, framerate,
                    self._value('fourcc'), float(self._value('retry_initial')),
                    float(self._value('retry_max')), self._value('camera_info_url'))
        except (SourceError, ValueError) as error:  # a missing file, an empty device name
            return UnavailableSource(kind, f'{error}; publishing nothing')
        return UnavailableSource(kind, f'source {kind!r} is not one of {", ".join(SOURCES)}: '
                                 'publishing nothing; restart with source:=sim, device or file')

    # ------------------------------------------------------------------ parameters
    def _refuse(self, changed: Mapping[str, Any]) -> str | None:
        """A new scenario or seed is loaded before it is accepted: a bad one is refused."""
        if isinstance(self._source, SimSource) and changed.keys() & {'scenario', 'seed', 'look'}:
            scenario = changed.get('scenario', self._value('scenario'))
            seed = changed.get('seed', self._value('seed'))
            look = changed.get('look', self._value('look'))
            try:
                self._pending_world = load_world(scenario, seed, self._image_size(), look)
            except (ScenarioError, ValueError) as error:
                return str(error)
        return None

    def _apply_parameters(self, changed: Mapping[str, Any]) -> None:
        source = self._source
        if self._pending_world is not None and isinstance(source, SimSource):
            world, self._pending_world = self._pending_world, None
            self._add_truth_publishers(world.tracked_names)  # before its first frame
            source.use_world(world)
            self.get_logger().info(f'now simulating {source.label()}')
        if 'framerate' in changed:
            if isinstance(source, (SimSource, FileSource)):
                source.framerate = float(self._value('framerate'))
            if self._timer is not None:
                self._restart_timer()
        if 'loop' in changed and isinstance(source, FileSource):
            source.set_loop(bool(self._value('loop')))

    def _value(self, name: str) -> Any:
        return self.parameters[name]

    def _seconds(self) -> float:
        """Now on the node's ROS clock (sim time with ``use_sim_time``), in seconds."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _image_size(self) -> tuple[int, int]:
        return (int(self._value('image_width')), int(self._value('image_height')))

    def _restart_timer(self) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
        period = 1.0 / float(self._value('framerate'))
        self._pacer.restart(period)
        self._timer = self.create_timer(period, self._on_frame_tick)

    def _on_frame_tick(self) -> None:
        # A tick a period late also makes the frame whose tick rcl skipped (frame_pacer).
        for _ in range(self._pacer.frames_due(self._seconds())):
            self._source.tick()

    # ------------------------------------------------------------------ what the source yields
    def _publish(self, frame: SourceFrame) -> None:
        # One thread publishes (the timer, or the device's capture thread): one message
        # is reused for every frame.
        if frame.stamp is None:
            stamp = self.get_clock().now().to_msg()
        else:
            stamp = Time(nanoseconds=round(frame.stamp * 1e9)).to_msg()
        header = Header(stamp=stamp, frame_id=self._value('frame_id'))
        self._image_msg = image_message(frame.image, header, self._image_msg)
        self.image_pub.publish(self._image_msg)
        self.info_pub.publish(calibration_message(frame.calibration, header))
        self._published += 1
        self._publish_rate.tick(self._seconds())
        if frame.truth and self._value('publish_ground_truth'):
            for name, polygon in frame.truth.items():
                publisher = self._truth_pubs[name]
                if publisher.get_subscription_count() > 0:  # a publish costs ~0.2 ms
                    publisher.publish(polygon_stamped_bytes(polygon, header))
        if self.compressed_pub.get_subscription_count() > 0:
            self._publish_compressed(frame, header)

    def _publish_compressed(self, frame: SourceFrame, header: Header) -> None:
        """The frame as JPEG; a frame OpenCV cannot encode is skipped with one error."""
        try:
            message = compressed_image_message(frame.image, header,
                                               int(self._value('jpeg_quality')))
        except (ValueError, cv2.error) as error:
            if not self._compress_failed:
                self.get_logger().error(f'camera/image_raw/compressed: {error}; skipping '
                                        'the frames it cannot encode')
            self._compress_failed = True
            return
        self.compressed_pub.publish(message)

    def _log(self, event: SourceEvent) -> None:
        # rclpy wants one severity per call site: one call per level.
        logger = self.get_logger()
        if event.level == 'error':
            logger.error(event.message)
        elif event.level == 'warn':
            logger.warning(event.message)
        elif event.level == 'info':
            logger.info(event.message)
        else:
            logger.debug(event.message)

    # ------------------------------------------------------------------ sim
    def _add_truth_publishers(self, names: tuple[str, ...]) -> None:
        for name in names:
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
        assert isinstance(self._source, SimSource)
        self._source.set_pressures(pressures)

    def _on_z_command(self, msg: Float64) -> None:
        if not math.isfinite(msg.data):
            self.get_logger().warning(f'/arm/z_command ignored: {msg.data} is not finite',
                                      throttle_duration_sec=5.0)
            return
        assert isinstance(self._source, SimSource)
        self._source.set_z_target(msg.data)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        assert isinstance(self._source, SimSource)
        response.success, response.message = self._source.reset()
        return response

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        self._diagnostic_ticks += 1
        source = self._value('source')
        requested = float(self._value('framerate'))
        achieved = self._publish_rate.rate(self._seconds())
        snapshot = self._source.status()
        level, message = summarize(snapshot, self._published, achieved, requested)
        values = {'source': source, 'frames_published': self._published,
                  'requested_rate': f'{requested:.2f}', 'achieved_rate': f'{achieved:.2f}',
                  'frames_caught_up': self._pacer.caught_up,
                  'frames_lost_late': self._pacer.lost, **snapshot.values}
        if snapshot.rate_label and self._diagnostic_ticks % 10 == 0:
            self.get_logger().info(f'{snapshot.rate_label}: {achieved:.1f} fps delivered '
                                   f'(asked {requested:g})')
        status = DiagnosticStatus(name=f'{self.get_name()}: {source}', hardware_id=source,
                                  level=_LEVELS[level], message=message,
                                  values=[KeyValue(key=k, value=str(v))
                                          for k, v in values.items()])
        self.diagnostics_pub.publish(DiagnosticArray(header=Header(
            stamp=self.get_clock().now().to_msg()), status=[status]))

    def destroy_node(self) -> None:
        self._source.stop()
        self._source.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    run_node(CameraNode, args)
