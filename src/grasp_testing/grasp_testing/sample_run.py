"""A recorded run made up by hand, whose figures are known in advance (tests of the figures
and the report, and a way to try ``report`` without running the graph).

60 frames at 30 Hz of a small world: ``finger1`` (a 10 × 30 px rectangle) moves right 1 px a
frame towards the fixed ``block`` and stops touching it (true distance 20 − i px, 0 from
frame 20 on). The snakes are the true outlines grown by exactly 0.5 px on every side;
``/contacts`` lags the truth by one frame (so the contact is detected one frame late);
frame 30 is never processed (no status, snakes or contacts: one dropped frame); every
command arrives 15 ms after its frame (plus keep-alive re-sends with an old stamp). The
supervisor goes idle → calibrate (frame 5) → touch (frame 20) → done (frame 50). The frames
are raw (``/camera/image_raw``) or, as the demo records them, the camera's compressed stream
(``/camera/image_raw/compressed``, PNG or JPEG).
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from grasp_common.stamps import ns_to_sec_nanosec

FRAMES = 60
PERIOD_NS = 33_333_333
T0 = 1_700_000_000_000_000_000
DROPPED = 30
PHASES = ((0, 'idle'), (5, 'calibrate'), (20, 'touch'), (50, 'done'))
COMMAND_DELAY_NS = 15_000_000
CAMERA_FORMATS = ('raw', 'png', 'jpeg')
EDGE_POINTS = 9  # points inside each edge of a snake, besides the corners


def stamp(i: int) -> int:
    return T0 + i * PERIOD_NS


def rectangle(x0: float, y0: float, x1: float, y1: float, inner: int = 0) -> np.ndarray:
    """Corners (and ``inner`` evenly spaced points inside each edge), object on the left."""
    corners = np.array([[x0, y0], [x0, y1], [x1, y1], [x1, y0]], float)
    points = []
    for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        points.append(a)
        points += [a + (b - a) * k / (inner + 1) for k in range(1, inner + 1)]
    return np.array(points)


def finger_truth(i: int) -> tuple[float, float, float, float]:
    x = 40 + min(i, 20)
    return (x, 20.0, x + 10.0, 50.0)


BLOCK = (70.0, 20.0, 100.0, 60.0)


def true_distance(i: int) -> float:
    return float(max(20 - i, 0))


def frame(i: int) -> np.ndarray:
    """Camera frame ``i``: the finger red, the block green on a dark background (RGB)."""
    rgb = np.full((120, 160, 3), 40, np.uint8)
    x0, y0, x1, y1 = (int(v) for v in finger_truth(i))
    rgb[y0:y1, x0:x1] = (220, 30, 30)
    bx0, by0, bx1, by1 = (int(v) for v in BLOCK)
    rgb[by0:by1, bx0:bx1] = (30, 200, 30)
    return rgb


def write_sample_run(path: Path, probe_ms: float | None = None, camera: str = 'raw',
                     load: dict | None = None) -> Path:
    """Write the run as a rosbag2 directory ``path`` (and, with ``probe_ms``, a latency
    probe beside it saying each command arrived that many ms after its frame). ``camera``:
    the frames as ``raw`` Images, or the compressed stream in ``png`` or ``jpeg``. With
    ``load`` (``{"start": [3 load averages], "end": [...], "cpus": n}``), a ``run.json``
    beside the bag says the machine's load, as the demo's does."""
    if camera not in CAMERA_FORMATS:
        raise ValueError(f'camera={camera!r}: one of {", ".join(CAMERA_FORMATS)}')
    # rosbags' own writer, not grasp_bags': the run is test data for the readers and the
    # report, and grasp_bags' tests depend on this package.
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types

    def header(ns: int):
        sec, nanosec = ns_to_sec_nanosec(ns)
        return types['std_msgs/msg/Header'](
            stamp=types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec),
            frame_id='camera_optical_frame')

    def polygon(ns: int, points: np.ndarray):
        return types['geometry_msgs/msg/PolygonStamped'](
            header=header(ns), polygon=types['geometry_msgs/msg/Polygon'](points=[
                types['geometry_msgs/msg/Point32'](x=float(x), y=float(y), z=0.0)
                for x, y in points]))

    def joints(ns: int, names, position=(), velocity=(), effort=()):
        return types['sensor_msgs/msg/JointState'](
            header=header(ns), name=list(names), position=np.array(position, float),
            velocity=np.array(velocity, float), effort=np.array(effort, float))

    def status(name, level, message, hardware_id='', values=()):
        return types['diagnostic_msgs/msg/DiagnosticStatus'](
            level=level, name=name, message=message, hardware_id=hardware_id,
            values=[types['diagnostic_msgs/msg/KeyValue'](key=k, value=str(v))
                    for k, v in values])

    def array(ns: int, statuses):
        return types['diagnostic_msgs/msg/DiagnosticArray'](header=header(ns), status=statuses)

    def image(ns: int, i: int):
        rgb = frame(i)
        if camera == 'raw':
            return types['sensor_msgs/msg/Image'](header=header(ns), height=120, width=160,
                                                  encoding='rgb8', is_bigendian=0, step=480,
                                                  data=rgb.reshape(-1))
        ok, encoded = cv2.imencode('.jpg' if camera == 'jpeg' else '.png',
                                   cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        assert ok
        return types['sensor_msgs/msg/CompressedImage'](
            header=header(ns), format=f'rgb8; {camera} compressed bgr8',
            data=encoded.reshape(-1))

    path = Path(path)
    messages: list[tuple[str, str, int, object]] = []

    def add(topic, msgtype, log_ns, message):
        messages.append((topic, msgtype, log_ns, message))

    phase_of = {}
    current = 'idle'
    for i in range(FRAMES):
        current = dict(PHASES).get(i, current)
        phase_of[i] = current
    for i in range(FRAMES):
        ns = stamp(i)
        if camera == 'raw':
            add('/camera/image_raw', 'sensor_msgs/msg/Image', ns + 2_000_000, image(ns, i))
        else:
            add('/camera/image_raw/compressed', 'sensor_msgs/msg/CompressedImage',
                ns + 2_000_000, image(ns, i))
        finger = rectangle(*finger_truth(i), inner=EDGE_POINTS)
        add('/sim/ground_truth/finger1', 'geometry_msgs/msg/PolygonStamped',
            ns + 1_000_000, polygon(ns, finger))
        add('/sim/ground_truth/block', 'geometry_msgs/msg/PolygonStamped',
            ns + 1_000_000, polygon(ns, rectangle(*BLOCK, inner=EDGE_POINTS)))
        if i % 30 == 0:
            add('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', ns + 500_000,
                array(ns, [status('camera: sim', 0, 'ok', 'camera',
                                  (('scenario', 'touch'), ('seed', 0)))]))
        add('/fma/state', 'sensor_msgs/msg/JointState', ns + 3_000_000,
            joints(ns, ['finger1_a', 'finger1_b'], effort=[1000.0 * i, 0.0]))
        if i == DROPPED:
            continue
        x0, y0, x1, y1 = finger_truth(i)
        add('/snakes/finger1', 'geometry_msgs/msg/PolygonStamped', ns + 10_000_000,
            polygon(ns, rectangle(x0 - 0.5, y0 - 0.5, x1 + 0.5, y1 + 0.5, EDGE_POINTS)))
        bx0, by0, bx1, by1 = BLOCK
        add('/snakes/block', 'geometry_msgs/msg/PolygonStamped', ns + 10_000_000,
            polygon(ns, rectangle(bx0 - 0.5, by0 - 0.5, bx1 + 0.5, by1 + 0.5,
                                  EDGE_POINTS)))
        add('/snakes/status', 'diagnostic_msgs/msg/DiagnosticArray', ns + 10_000_000,
            array(ns, [status('snake_tracker/finger1', 0, 'tracking', 'finger1'),
                       status('snake_tracker/block', 0, 'tracking', 'block'),
                       status('snake_tracker', 0, '', 'snake_tracker')]))
        add('/contacts', 'sensor_msgs/msg/JointState', ns + 12_000_000,
            joints(ns, ['finger1|block'], position=[true_distance(max(i - 1, 0))],
                   velocity=[-30.0]))
        if phase_of[i] != 'idle':
            add('/fma/command', 'sensor_msgs/msg/JointState', ns + COMMAND_DELAY_NS,
                joints(ns, ['finger1_a'], effort=[1000.0 * i]))
            if phase_of[i - 1] != 'idle' and i - 1 != DROPPED:
                # a keep-alive re-send of the previous command, with its old stamp
                add('/fma/command', 'sensor_msgs/msg/JointState', ns + 25_000_000,
                    joints(stamp(i - 1), ['finger1_a'], effort=[1000.0 * (i - 1)]))
        add('/supervisor/status', 'diagnostic_msgs/msg/DiagnosticArray', ns + 13_000_000,
            array(ns, [status('supervisor', 0, f'{phase_of[i]}', 'grasp_supervisor',
                              (('phase', phase_of[i]), ('attempt', 1),
                               ('reason', f'reason of {phase_of[i]}')))]))
    for i, phase in PHASES:
        add('/supervisor/phase', 'std_msgs/msg/String', stamp(i) + 12_500_000,
            types['std_msgs/msg/String'](data=phase))
    add('/arm/z_command', 'std_msgs/msg/Float64', stamp(55),
        types['std_msgs/msg/Float64'](data=0.0))
    messages.sort(key=lambda m: m[2])
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {}
        for topic, msgtype, log_ns, message in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[topic], log_ns,
                         bytes(store.serialize_cdr(message, msgtype)))
    if probe_ms is not None:
        rows = [[stamp(i), stamp(i) + int(probe_ms * 1e6)] for i in range(5, FRAMES)
                if i != DROPPED]
        (path.parent / 'latency_probe.json').write_text(
            json.dumps({'topics': {'/fma/command': rows}}))
    if load is not None:
        (path.parent / 'run.json').write_text(json.dumps({'scenario': 'touch', 'load': load}))
    return path
