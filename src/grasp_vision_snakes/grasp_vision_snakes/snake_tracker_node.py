"""ROS shell of the tracker: images in, one snake per object out.

Subscribes ``camera/image_raw`` (sensor-data QoS: always the freshest frame; with
``image_transport: compressed``, ``camera/image_raw/compressed``) and
``snakes/<object>/init``; publishes ``snakes/<object>``, ``snakes/status`` and
``snakes/debug_image``; serves ``snakes/reinitialize``. Every output carries the image's
header. The algorithm is :class:`grasp_vision_snakes.pipeline.TrackingPipeline`.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PolygonStamped
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import CompressedImage, Image
from std_srvs.srv import Trigger

from grasp_common.polygons import InvalidPolygonError
from grasp_common.stamps import stamp_to_ns
from grasp_runtime import run_node
from grasp_vision_snakes.image_codec import ImageDecodeError
from grasp_vision_snakes.messages import polygon_points
from grasp_vision_snakes.parameters import (
    SPECS,
    object_spec,
    tracker_parameters,
)
from grasp_vision_snakes.pipeline import TrackingPipeline

RELIABLE_10 = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def _descriptor(description: str, low=None, high=None, integer=False, **kwargs):
    descriptor = ParameterDescriptor(description=description, **kwargs)
    if low is not None and high is not None:
        if integer:
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high))]
        else:
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(low), to_value=float(high))
            ]
    return descriptor


class SnakeTrackerNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('snake_tracker', **kwargs)
        self.objects: list[str] = list(self.declare_parameter(
            'objects', Parameter.Type.STRING_ARRAY,
            ParameterDescriptor(description='names of the objects to track, one snake each',
                                read_only=True),
        ).value or [])
        self.image_transport = self.declare_parameter(
            'image_transport', 'raw',
            ParameterDescriptor(description='raw: sensor_msgs/Image on camera/image_raw; '
                                'compressed: CompressedImage on camera/image_raw/compressed',
                                read_only=True),
        ).value
        self.publish_debug = self.declare_parameter(
            'publish_debug_image', True,
            ParameterDescriptor(description='draw the snakes on the frame and publish it on '
                                'snakes/debug_image (only while someone subscribes)'),
        ).value
        for spec in SPECS:
            default = spec.default
            self.declare_parameter(spec.name, default, _descriptor(
                spec.description, spec.low, spec.high,
                integer=isinstance(default, int) and not isinstance(default, bool)))
        for name in self.objects:
            for suffix, text in (
                ('polygon', 'initial polygon in pixels on the first frame, flat [x0, y0, ...]'),
                ('color_range', 'object colour, OpenCV HSV [h_lo, s_lo, v_lo, h_hi, s_hi, '
                 'v_hi] (H 0..179, wraps when h_lo > h_hi); learned inside the polygon if '
                 'not given'),
            ):
                self.declare_parameter(f'{name}.{suffix}', None,
                                       ParameterDescriptor(description=text, dynamic_typing=True))
            self.declare_parameter(f'{name}.appearance', 'auto', ParameterDescriptor(
                description='object model: histogram (colour histograms of the object and its '
                'surroundings, for real scenes), hsv_box (the paper\'s colour box), or auto '
                '(hsv_box when color_range is given, else histogram)',
                additional_constraints='one of: auto, histogram, hsv_box'))

        self.pipeline: TrackingPipeline | None = None
        self.configuration_error = ''
        try:
            self.pipeline = self._build_pipeline()
            for name in self.objects:
                self.get_logger().info(
                    f'{name}: {self.pipeline.tracker.appearance_of(name)} appearance')
        except ValueError as error:
            self.configuration_error = str(error)
            self.get_logger().error(f'not tracking: {error}')
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.polygon_publishers = {
            name: self.create_publisher(PolygonStamped, f'snakes/{name}', RELIABLE_10)
            for name in self.objects
        }
        self.status_publisher = self.create_publisher(DiagnosticArray, 'snakes/status', RELIABLE_10)
        self.debug_publisher = self.create_publisher(
            Image, 'snakes/debug_image', QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
        )
        for name in self.objects:
            self.create_subscription(
                PolygonStamped, f'snakes/{name}/init',
                lambda message, name=name: self._on_init(name, message), RELIABLE_10,
            )
        if self.image_transport == 'compressed':
            self.create_subscription(CompressedImage, 'camera/image_raw/compressed',
                                     self._on_image, qos_profile_sensor_data)
        else:
            if self.image_transport != 'raw':
                self.get_logger().error(
                    f'image_transport {self.image_transport!r} is not raw or compressed; '
                    'using raw')
            self.create_subscription(Image, 'camera/image_raw', self._on_image,
                                     qos_profile_sensor_data)
        self.create_service(Trigger, 'snakes/reinitialize', self._on_reinitialize)
        self.frames = 0
        self.decode_errors = 0
        self._last_error_log = 0.0
        self._frame_times: list[float] = []
        self._image_ages: list[float] = []  # s from each image's stamp to its arrival here

    def _object_parameters(self, name: str, overrides: dict | None = None):
        overrides = overrides or {}
        polygon = overrides.get(f'{name}.polygon', self.get_parameter(f'{name}.polygon').value)
        colour = overrides.get(f'{name}.color_range',
                               self.get_parameter(f'{name}.color_range').value)
        appearance = overrides.get(f'{name}.appearance',
                                   self.get_parameter(f'{name}.appearance').value)
        return polygon, colour, appearance

    def _build_pipeline(self) -> TrackingPipeline:
        if not self.objects:
            raise ValueError('no objects configured: set objects and <name>.polygon and/or '
                             '<name>.color_range (see config/snake_tracker.yaml)')
        specs = [object_spec(name, *self._object_parameters(name)) for name in self.objects]
        values = {spec.name: self.get_parameter(spec.name).value for spec in SPECS}
        return TrackingPipeline(specs, tracker_parameters(values))

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        tuning = {p.name: p.value for p in parameters if p.name in {s.name for s in SPECS}}
        objects = {p.name: p.value for p in parameters if '.' in p.name
                   and p.name.split('.', 1)[0] in self.objects}
        try:
            if self.pipeline is not None and tuning:
                current = self.pipeline.tracker.params
                self.pipeline.tracker.set_parameters(tracker_parameters(tuning, current))
            for name in {key.split('.', 1)[0] for key in objects}:
                spec = object_spec(name, *self._object_parameters(name, objects))
                if self.pipeline is not None:
                    if f'{name}.color_range' in objects:
                        self.pipeline.tracker.set_colour(name, spec.colour)
                    if f'{name}.appearance' in objects:
                        self.pipeline.tracker.set_appearance(name, spec.appearance)
                    if f'{name}.polygon' in objects and spec.polygon is not None:
                        self.pipeline.tracker.set_polygon(name, spec.polygon)
        except (ValueError, KeyError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        if 'publish_debug_image' in {p.name for p in parameters}:
            self.publish_debug = bool(next(p.value for p in parameters
                                           if p.name == 'publish_debug_image'))
        return SetParametersResult(successful=True)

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
        # The control loop waits for the polygons: they go first, the debug image last.
        for name, polygon in frame.polygons.items():
            self.polygon_publishers[name].publish(polygon)
        self.frames += 1
        self._frame_times = [*self._frame_times[-99:], frame.process_seconds]
        frame.status.status.append(self._node_status())
        self.status_publisher.publish(frame.status)
        if want_debug:
            self.debug_publisher.publish(frame.make_debug_image())

    def _node_status(self) -> DiagnosticStatus:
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
                KeyValue(key='decode_errors', value=str(self.decode_errors)),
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
