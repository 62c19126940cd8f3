"""ROS messages of what a source yields: Image, CompressedImage, CameraInfo (no rclpy); its
truth polygons are ``grasp_common.polygon_wire.polygon_stamped_bytes``.

Without cv_bridge (not on PyPI); shared by the camera node, the benchmarks and the tools
that write sample bags.
"""

from __future__ import annotations

import array

import cv2
import numpy as np
from sensor_msgs.msg import CameraInfo, CompressedImage, Image
from std_msgs.msg import Header

from fma_sim_camera.camera_calibration import CameraCalibration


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


# What image_transport's compressed plugin writes for an rgb8 frame encoded as JPEG.
JPEG_FORMAT = 'rgb8; jpeg compressed bgr8'


def compressed_image_message(frame: np.ndarray, header: Header,
                             quality: int) -> CompressedImage:
    """A JPEG CompressedImage of an (H, W, 3) uint8 RGB array, as image_transport's
    ``compressed`` transport sends it (``camera/image_raw/compressed``).

    About 1 ms and 25 KB for a 640×480 simulator frame at quality 90, against 900 KB raw:
    what the demo records. Raises ``ValueError`` if OpenCV cannot encode the frame.
    """
    ok, encoded = cv2.imencode('.jpg', cv2.cvtColor(np.ascontiguousarray(frame, np.uint8),
                                                    cv2.COLOR_RGB2BGR),
                               [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError(f'OpenCV could not encode a {frame.shape} frame as JPEG')
    data = array.array('B')
    data.frombytes(encoded.data)
    return CompressedImage(header=header, format=JPEG_FORMAT, data=data)


def calibration_message(calibration: CameraCalibration, header: Header) -> CameraInfo:
    """The CameraInfo of ``calibration``: K, D, R, P, distortion model and image size."""
    return CameraInfo(header=header, width=calibration.width, height=calibration.height,
                      distortion_model=calibration.distortion_model, d=list(calibration.d),
                      k=list(calibration.k), r=list(calibration.r), p=list(calibration.p))


def camera_info_message(k: np.ndarray, width: int, height: int, header: Header) -> CameraInfo:
    """A distortion-free pinhole CameraInfo with intrinsics ``k``."""
    return calibration_message(CameraCalibration.pinhole(k, width, height), header)

