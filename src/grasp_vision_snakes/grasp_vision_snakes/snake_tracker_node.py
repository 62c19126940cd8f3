"""ROS shell of the tracker: images in, one snake per object out.

Subscribes ``camera/image_raw`` (best effort, the two freshest frames; with
``image_transport: compressed``, ``camera/image_raw/compressed``) and
``snakes/<object>/init``; publishes ``snakes/<object>``, ``snakes/status`` and
``snakes/debug_image``, and with ``publish_contacts`` also ``contacts``; serves
``snakes/reinitialize``. Every output carries the image's header. The algorithm is
:class:`grasp_vision_snakes.pipeline.TrackingPipeline`.

A process that runs this node beside its consumer (``grasp_bringup``'s ``vision_control``)
registers a frame listener (:meth:`SnakeTrackerNode.add_frame_listener`): it gets every
frame's messages by a call, before they are published, instead of through DDS.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import partial
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PolygonStamped
from rclpy.node import Node
from sensor_msgs.msg import CompressedImage, Image, JointState
from std_srvs.srv import Trigger

from grasp_common.log_throttle import LogThrottle
from grasp_common.polygons import InvalidPolygonError
from grasp_common.stamps import stamp_to_ns
from grasp_runtime import qos, run_node
from grasp_runtime.bounded_polygons import BoundedPolygonSubscription
from grasp_runtime.latest_only import LatestOnly
from grasp_runtime.node_parameters import NodeParameters
from grasp_vision_snakes.algorithm.greedy_backend import warm_up
from grasp_vision_snakes.algorithm.tracker import ObjectSpec
from grasp_vision_snakes.image_codec import ImageDecodeError
from grasp_vision_snakes.messages import polygon_points
from grasp_vision_snakes.parameters import (
    NODE_SPECS,
    OBJECTS,
    SPEC_BY_NAME,
    SPECS,
    object_parameter_specs,
    object_spec,
    tracker_parameters,
)
from grasp_vision_snakes.pipeline import TrackedFrame, TrackingPipeline

#: Called with each tracked frame once its messages are published (in-process consumers).
FrameListener = Callable[[TrackedFrame], None]


class SnakeTrackerNode(Node):
    def __init__(self, publish_contacts: bool | None = None, **kwargs) -> None:
        """``publish_contacts``: True or False overrides the parameter (a process that
        needs the contacts); None takes it."""
        super().__init__('snake_tracker', **kwargs)
        self.objects: list[str] = list(NodeParameters(self, (OBJECTS,))['objects'])
        specs = [*NODE_SPECS, *SPECS]
        for name in self.objects:
            specs += object_parameter_specs(name)
        self.parameters = NodeParameters(self, specs, check=self._parameter_problems,
                                         apply=self._apply_parameters)
        self.image_transport = self.parameters['image_transport']
        self.publish_debug = self.parameters['publish_debug_image']
        self.publish_contacts = bool(self.parameters['publish_contacts']
                                     if publish_contacts is None else publish_contacts)
        self._frame_listeners: list[FrameListener] = []

        self.pipeline: TrackingPipeline | None = None
        self.configuration_error = ''
        try:
            self.pipeline = self._build_pipeline()
            for name in self.objects:
                self.get_logger().info(
                    f'{name}: {self.pipeline.tracker.appearance_of(name)} appearance')
            self._warm_up_fit()
        except ValueError as error:
            self.configuration_error = str(error)
            self.get_logger().error(f'not tracking: {error}')

        self.polygon_publishers = {
            name: self.create_publisher(PolygonStamped, f'snakes/{name}', qos.DEFAULT)
            for name in self.objects
        }
        self.status_publisher = self.create_publisher(DiagnosticArray, 'snakes/status', qos.DEFAULT)
        self.contacts_publisher = (self.create_publisher(JointState, 'contacts', qos.DEFAULT)
                                   if self.publish_contacts else None)
        self.debug_publisher = self.create_publisher(
            Image, 'snakes/debug_image', qos.IMAGES
        )
        # Drawn and published beside the loop, the newest frame only: the next image never
        # waits for the debug image of the last one.
        self._debug_worker: LatestOnly[TrackedFrame] = LatestOnly(
            self._publish_debug_image, 'snake_tracker_debug_image', self._debug_image_failed)
        self._dropped = LogThrottle(period=5.0)
        self.init_subscriptions = [
            BoundedPolygonSubscription(
                self, f'snakes/{name}/init', partial(self._on_init, name),
                max_points=lambda: self.parameters['max_polygon_points'], warnings=self._dropped)
            for name in self.objects
        ]
        # The newest two frames (depth 2): a stall of one frame costs no frame, and a tracker
        # behind the camera never works through a queue of old frames.
        if self.image_transport == 'compressed':
            self.create_subscription(CompressedImage, 'camera/image_raw/compressed',
                                     self._on_image, qos.LATEST_FRAME)
        else:
            self.create_subscription(Image, 'camera/image_raw', self._on_image,
                                     qos.LATEST_FRAME)
        self.create_service(Trigger, 'snakes/reinitialize', self._on_reinitialize)
        self.frames = 0
        self.decode_errors = 0
        self._last_error_log = 0.0
        self._frame_times: list[float] = []
        self._image_ages: list[float] = []  # s from each image's stamp to its arrival here

    def _warm_up_fit(self) -> None:
        """Compile the greedy fit's kernel now (or load it from numba's cache), not on the
        first frame, and say what runs the fit."""
        assert self.pipeline is not None, 'called with a pipeline'
        started = time.perf_counter()
        choice = warm_up(self.pipeline.tracker.params.greedy.kernel)
        line = f'{choice.describe()} (ready in {time.perf_counter() - started:.2f} s)'
        if choice.fell_back:
            self.get_logger().warning(line)
        else:
            self.get_logger().info(line)

    def _object_spec(self, name: str, values: Mapping[str, Any]) -> ObjectSpec:
        return object_spec(name, values[f'{name}.polygon'], values[f'{name}.color_range'],
                           values[f'{name}.appearance'], values['max_polygon_points'])

    def _build_pipeline(self) -> TrackingPipeline:
        if not self.objects:
            raise ValueError('no objects configured: set objects and <name>.polygon and/or '
                             '<name>.color_range (see config/snake_tracker.yaml)')
        values = self.parameters.values
        specs = [self._object_spec(name, values) for name in self.objects]
        params = tracker_parameters({spec.name: values[spec.name] for spec in SPECS})
        if self.publish_contacts:
            try:
                return TrackingPipeline(specs, params, list(values['pairs']))
            except ValueError as error:  # the pairs: track all the same, without contacts
                self.get_logger().error(f'not publishing contacts: {error}')
        return TrackingPipeline(specs, params)

    def _parameter_problems(self, values: Mapping[str, Any]) -> list[str]:
        """What the tracker cannot run with: inconsistent tuning, an unusable object."""
        problems = []
        try:
            tracker_parameters({spec.name: values[spec.name] for spec in SPECS})
        except ValueError as error:
            problems.append(str(error))
        for name in self.objects:
            try:
                self._object_spec(name, values)
            except ValueError as error:
                problems.append(str(error))
        return problems

    def _apply_parameters(self, changed: Mapping[str, Any]) -> None:
        values = self.parameters.values
        if 'publish_debug_image' in changed:
            self.publish_debug = bool(changed['publish_debug_image'])
        if self.pipeline is None:
            return
        tracker = self.pipeline.tracker
        if SPEC_BY_NAME.keys() & changed.keys():
            tracker.set_parameters(tracker_parameters(
                {spec.name: values[spec.name] for spec in SPECS}))
            if 'kernel' in changed:
                self._warm_up_fit()
        for name in {key.split('.', 1)[0] for key in changed if '.' in key} & set(self.objects):
            spec = self._object_spec(name, values)
            if f'{name}.color_range' in changed:
                tracker.set_colour(name, spec.colour)
            if f'{name}.appearance' in changed:
                tracker.set_appearance(name, spec.appearance)
            if f'{name}.polygon' in changed and spec.polygon is not None:
                tracker.set_polygon(name, spec.polygon)

    def _on_init(self, name: str, message: PolygonStamped) -> None:
        if self.pipeline is None:
            self.get_logger().error(f'ignoring snakes/{name}/init: {self.configuration_error}')
            return
        try:
            self.pipeline.tracker.set_polygon(name, polygon_points(message))
        except InvalidPolygonError as error:
            self.get_logger().error(f'ignoring snakes/{name}/init: {error}')
            return
        self.get_logger().info(f'{name}: re-initialised by hand on the next frame')

    def _on_reinitialize(self, request: Trigger.Request, response: Trigger.Response):
        if self.pipeline is None:
            response.success, response.message = False, self.configuration_error
            return response
        without = self.pipeline.tracker.reinitialise()
        response.success = not without
        response.message = (
            'automatic initialisation on the next frame'
            if not without else f'no colour known yet for {without}; the others re-initialise'
        )
        return response

    def add_frame_listener(self, listener: FrameListener) -> None:
        """Call ``listener(frame)`` with each frame, before its contacts, polygons and status
        are published (a controller in this process acts first)."""
        self._frame_listeners.append(listener)

    def _on_image(self, message: Image | CompressedImage) -> None:
        arrived_ns = self.get_clock().now().nanoseconds
        age = (arrived_ns - stamp_to_ns(message.header.stamp)) * 1e-9
        self._image_ages = [*self._image_ages[-99:], age]
        if self.pipeline is None:
            self._publish_unconfigured(message)
            return
        want_debug = self.publish_debug and self.debug_publisher.get_subscription_count() > 0
        try:
            frame = self.pipeline.track(message)
        except ImageDecodeError as error:
            self.decode_errors += 1
            now = time.monotonic()
            if now - self._last_error_log > 5.0:
                self.get_logger().error(f'cannot track this image: {error} '
                                        f'({self.decode_errors} so far)')
                self._last_error_log = now
            return
        self.frames += 1
        self._frame_times = [*self._frame_times[-99:], frame.process_seconds]
        frame.status.status.append(self._node_status(age, frame.process_seconds))
        # The control loop waits for this frame: a controller in this process first (a
        # publish to other processes converts and delivers the message), then the contacts and the
        # polygons, the debug image last.
        for listener in self._frame_listeners:
            listener(frame)
        if self.contacts_publisher is not None and frame.contacts is not None:
            self.contacts_publisher.publish(frame.contacts)
        for name, polygon in frame.serialized_polygons.items():
            self.polygon_publishers[name].publish(polygon)
        self.status_publisher.publish(frame.status)
        if want_debug:
            self._debug_worker.submit(frame)

    def _publish_debug_image(self, frame: TrackedFrame) -> None:
        self.debug_publisher.publish(frame.make_debug_image())

    def _debug_image_failed(self, error: BaseException) -> None:
        self.get_logger().error(f'snakes/debug_image: {error}', throttle_duration_sec=5.0)

    def destroy_node(self) -> None:
        self._debug_worker.close()
        super().destroy_node()

    def _node_status(self, image_age: float, process_seconds: float) -> DiagnosticStatus:
        """The node's status of this frame: its own times (``image_age_ms``: stamp to its
        arrival here, ``process_ms``: decoding and tracking) and the medians of the last 100."""
        times = sorted(self._frame_times)
        median = times[len(times) // 2] * 1000 if times else 0.0
        ages = sorted(self._image_ages)
        age = ages[len(ages) // 2] * 1000 if ages else 0.0
        return DiagnosticStatus(
            level=DiagnosticStatus.OK, name='snake_tracker', hardware_id='snake_tracker',
            message='tracking', values=[
                KeyValue(key='frames', value=str(self.frames)),
                KeyValue(key='process_ms_median', value=f'{median:.2f}'),
                KeyValue(key='image_age_ms_median', value=f'{age:.2f}'),
                KeyValue(key='image_age_ms', value=f'{image_age * 1000:.2f}'),
                KeyValue(key='process_ms', value=f'{process_seconds * 1000:.2f}'),
                KeyValue(key='decode_errors', value=str(self.decode_errors)),
                KeyValue(key='oversize_polygons_dropped',
                         value=str(sum(s.oversize for s in self.init_subscriptions))),
            ])

    def _publish_unconfigured(self, message) -> None:
        array = DiagnosticArray(header=message.header)
        array.status.append(DiagnosticStatus(
            level=DiagnosticStatus.ERROR, name='snake_tracker', hardware_id='snake_tracker',
            message=f'not tracking: {self.configuration_error}'))
        self.status_publisher.publish(array)


def main(args: list[str] | None = None) -> None:
    run_node(SnakeTrackerNode, args)


if __name__ == '__main__':
    main()
