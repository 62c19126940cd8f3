"""One image message in, the tracker's messages out: the code path of node and track_bag.

The ``snake_tracker`` node publishes what :meth:`TrackingPipeline.track` returns; the
``contact_monitor`` node feeds the polygons it hears to a :class:`ContactMonitor`;
``track_bag`` does both in one process, with the same classes. No rclpy here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PolygonStamped
import numpy as np
from sensor_msgs.msg import CompressedImage, Image

from grasp_vision_snakes.algorithm.tracker import (
    ObjectResult,
    ObjectSpec,
    SnakeTracker,
    TrackerParameters,
)
from grasp_vision_snakes.debug_image import draw_snakes
from grasp_vision_snakes.messages import (
    image_message_to_rgb,
    polygon_message,
    rgb_image_message,
    status_message,
)


@dataclass
class TrackedFrame:
    """The messages of one frame, all stamped with the image's header."""

    polygons: dict[str, PolygonStamped]  # objects not lost
    status: DiagnosticArray
    results: list[ObjectResult]
    rgb: np.ndarray  # the decoded frame, for the debug image
    debug_image: Image | None = None
    process_seconds: float = 0.0  # decoding and tracking, not the debug image

    def make_debug_image(self) -> Image:
        """The frame with the snakes drawn, as an Image stamped like it (kept in ``debug_image``).

        Separate from :meth:`TrackingPipeline.track` so that a node can publish the polygons
        first: drawing and encoding the debug image takes a few ms the control loop need not wait.
        """
        if self.debug_image is None:
            self.debug_image = rgb_image_message(draw_snakes(self.rgb, self.results),
                                                 self.status.header)
        return self.debug_image


@dataclass
class TrackingPipeline:
    objects: list[ObjectSpec]
    params: TrackerParameters = field(default_factory=TrackerParameters)

    def __post_init__(self) -> None:
        self.tracker = SnakeTracker(self.objects, self.params)

    def track(self, image: Image | CompressedImage, debug_image: bool = False) -> TrackedFrame:
        """Track one frame; raises ImageDecodeError (a ValueError) for an unusable image.

        With ``debug_image`` the frame's debug image is made too (see
        :meth:`TrackedFrame.make_debug_image`, which a node calls after publishing).
        """
        started = time.perf_counter()
        rgb = image_message_to_rgb(image)
        results = self.tracker.process(rgb)
        header = image.header
        polygons = {
            r.name: polygon_message(r.polygon, header) for r in results if r.polygon is not None
        }
        frame = TrackedFrame(polygons, status_message(results, header), results, rgb)
        frame.process_seconds = time.perf_counter() - started
        if debug_image:
            frame.make_debug_image()
        return frame
