"""Write the sample bags of bags/ from the simulated world, headless and deterministic.

    source tools/env.sh && python bags/make_sample_bags.py [--out bags]

The same ``World`` and message builders as the ``camera`` node of fma_sim_camera, stepped at
a fixed frame rate instead of a wall-clock timer, so every run writes the same bags. Each
frame's image, camera info and ground-truth polygons share one stamp (frame index / rate
after a fixed start time), as the node stamps them; the log time of every message is its
stamp (a recorder that received it at once). See bags/README.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
from rclpy.serialization import serialize_message
from sensor_msgs.msg import CompressedImage, JointState
from std_msgs.msg import Float64, Header

from fma_sim_camera.messages import camera_info_message, image_message
from fma_sim_camera.world import World
from grasp_bags.writer import BagWriter
from grasp_common.polygon_wire import polygon_stamped_bytes

START_NS = 1_700_000_000 * 10**9  # the recordings' clock at their first frame
FRAME_ID = 'camera_optical_frame'
CHAMBERS = ('finger1_a', 'finger1_b', 'finger1_c', 'finger2_a', 'finger2_b', 'finger2_c',
            'finger3_a', 'finger3_b', 'finger3_c')


def ramp(t: float, start: float, end: float, value: float) -> float:
    """0 before ``start``, ``value`` after ``end``, linear in between."""
    return value * min(1.0, max(0.0, (t - start) / (end - start)))


def touch_inputs(t: float) -> tuple[dict[str, float], float | None]:
    """finger1_a from 0 to 130 kPa in 2.5 s (contact at about 110 kPa), then held."""
    return {'finger1_a': ramp(t, 0.2, 2.7, 130e3)}, None


def grasp_extract_inputs(t: float) -> tuple[dict[str, float], float | None]:
    """finger1_a and finger2_a to 50 kPa in 2 s (contact at about 40), then lift 2 cm."""
    pressure = ramp(t, 0.2, 2.2, 50e3)
    return {'finger1_a': pressure, 'finger2_a': pressure}, (0.02 if t >= 2.6 else 0.0)


SAMPLES = {
    # name: (scenario, look, image size, rate Hz, seconds, inputs, JPEG quality or 0 for raw)
    'touch': ('touch', 'flat', (320, 240), 10.0, 3.5, touch_inputs, 0),
    'grasp_extract': ('grasp_extract', 'flat', (640, 480), 15.0, 5.0, grasp_extract_inputs, 90),
    'grasp_extract_realistic': ('grasp_extract', 'realistic', (640, 480), 15.0, 5.0,
                                grasp_extract_inputs, 75),
}


def write_sample(name: str, out: Path) -> Path:
    scenario, look, size, rate, seconds, inputs, jpeg = SAMPLES[name]
    world = World.from_scenario(scenario, seed=0, image_size=size, look=look)
    path = out / name
    with BagWriter(path, overwrite=True, compression='zstd') as bag:
        for index in range(round(seconds * rate)):
            t = index / rate
            pressures, z = inputs(t)
            frame = world.step(1.0 / rate, pressures, z)
            stamp = START_NS + round(index * 1e9 / rate)
            header = Header(frame_id=FRAME_ID)
            header.stamp.sec, header.stamp.nanosec = divmod(stamp, 10**9)
            state = JointState(header=header, name=list(CHAMBERS),
                               effort=[float(frame.state.pressures[c]) for c in CHAMBERS])
            bag.write('/fma/state', 'sensor_msgs/msg/JointState', stamp,
                      serialize_message(state))
            if z is not None:
                bag.write('/arm/z_command', 'std_msgs/msg/Float64', stamp,
                          serialize_message(Float64(data=z)))
            if jpeg:
                bgr = cv2.cvtColor(frame.image, cv2.COLOR_RGB2BGR)
                ok, data = cv2.imencode('.jpg', bgr, [cv2.IMWRITE_JPEG_QUALITY, jpeg])
                assert ok
                image = CompressedImage(header=header, format='rgb8; jpeg compressed bgr8',
                                        data=data.tobytes())
                bag.write('/camera/image_raw/compressed', 'sensor_msgs/msg/CompressedImage',
                          stamp, serialize_message(image))
            else:
                bag.write('/camera/image_raw', 'sensor_msgs/msg/Image', stamp,
                          serialize_message(image_message(frame.image, header)))
            info = camera_info_message(world.camera_matrix(), size[0], size[1], header)
            bag.write('/camera/camera_info', 'sensor_msgs/msg/CameraInfo', stamp,
                      serialize_message(info))
            for part, polygon in frame.truth.items():
                bag.write(f'/sim/ground_truth/{part}', 'geometry_msgs/msg/PolygonStamped',
                          stamp, polygon_stamped_bytes(polygon, header))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, default=Path(__file__).resolve().parent)
    parser.add_argument('names', nargs='*', help=f'which ones (default all: {", ".join(SAMPLES)})')
    args = parser.parse_args()
    unknown = set(args.names) - set(SAMPLES)
    if unknown:
        parser.error(f'unknown sample {", ".join(sorted(unknown))}; known: {", ".join(SAMPLES)}')
    for name in args.names or SAMPLES:
        path = write_sample(name, args.out)
        size = sum(f.stat().st_size for f in path.iterdir())
        print(f'{path}: {size / 1e6:.1f} MB')
        if SAMPLES[name][1] == 'realistic':
            print(f'{name}: outlines for its tracker parameters:')
            for part, polygon in rest_outlines(name).items():
                print(f'  {part}: {polygon}')


def rest_outlines(name: str) -> dict[str, list[float]]:
    """The parts' outlines on a sample's first frame, flat, for ``<part>.polygon``."""
    scenario, look, size, *_ = SAMPLES[name]
    truth = World.from_scenario(scenario, seed=0, image_size=size, look=look).truth()
    return {part: [round(float(v), 1) for v in polygon.reshape(-1)]
            for part, polygon in truth.items()}


if __name__ == '__main__':
    main()
