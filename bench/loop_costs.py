#!/usr/bin/env python3
"""What the loop's parts cost, one at a time: the figures behind the loop's design choices.

1. ``distance``: the contact distance between two outlines of the tracker's size (a finger of
   84 points, a bolt of 90), on numpy (``grasp_common.collision.outline_distance``) and
   compiled (``distance_kernel.compiled_outline_distance``), µs a pair, at 0.5, 3, 20 and
   150 px, and two fingers 370 px apart.
2. ``pipeline``: ``TrackingPipeline.track`` on grasp_extract at 640×480 (the frames
   ``live_loop.py`` replays) with contacts on, ms a frame of each part: decoding, the image
   motion (histogram objects), features, fit, judgement, sub-pixel outline, contacts, status
   message, and the polygons' bytes the node makes after its frame listeners; for the flat
   look with the sample bag's HSV boxes (``bags/grasp_extract_tracker.yaml``) and the
   realistic look with the histogram model (``bags/grasp_extract_realistic_tracker.yaml``).
3. ``receive``: the CPU a subscriber spends on each 640×480 ``rgb8`` frame it takes (a child
   publishes 225 at 60 Hz, another subscribes on the tracker's QoS and reads ``getrusage``),
   with glibc's default allocator and with ``grasp_runtime.allocator.keep_freed_memory``.
   DDS stays on loopback, in a domain reserved for the run.
4. ``polygon``: the CPU a publisher spends on each PolygonStamped of 84 points it sends to a
   subscriber in another process: built from Point32 objects and published, against its CDR
   bytes written from numpy (``grasp_common.polygon_wire.polygon_stamped_bytes``) and
   published as they are; 300 of each, taking turns, at 60 Hz.

    source tools/env.sh && python bench/loop_costs.py [--parts distance pipeline receive polygon]

Not run by ``run_all.py``: a diagnosis. On a shared machine compare the ratios of one run.
"""

from __future__ import annotations

import os

for _variable in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_variable, '1')  # before numpy is imported: one thread

import argparse  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from timing import timed  # noqa: E402

BENCH = Path(__file__).resolve().parent
WORKSPACE = BENCH.parent
PARTS = ('distance', 'pipeline', 'receive', 'polygon')


def disc(centre: tuple[float, float], radius: float, count: int) -> np.ndarray:
    angle = np.linspace(0.0, 2 * np.pi, count, endpoint=False)
    return np.column_stack([centre[0] + radius * np.cos(angle),
                            centre[1] + radius * np.sin(angle)])


def per_call_us(function: Callable[[], object], repeats: int) -> float:
    started = time.perf_counter()
    for _ in range(repeats):
        function()
    return (time.perf_counter() - started) / repeats * 1e6


def measure_distance(repeats: int) -> None:
    from grasp_common.collision import outline_distance
    from grasp_testing.synthetic_images import rectangle_outline
    from grasp_vision_snakes.algorithm.distance_kernel import compiled_outline_distance

    bolt = disc((320.0, 300.0), 40.0, 90)
    cases = {f'finger {gap:g} px from the bolt':
             (rectangle_outline(250 - gap, 150, 280 - gap, 310, 84), bolt)
             for gap in (0.5, 3.0, 20.0, 150.0)}
    cases['two fingers 370 px apart'] = (rectangle_outline(100, 150, 130, 310, 84),
                                         rectangle_outline(500, 150, 530, 310, 84))
    compiled_outline_distance(*cases['two fingers 370 px apart'])  # compile or load the cache
    print('contact distance, µs a pair (84- and 90-point outlines)')
    print(f'  {"case":<30} {"numpy":>8} {"compiled":>9} {"ratio":>6}')
    for name, (a, b) in cases.items():
        assert abs(outline_distance(a, b) - compiled_outline_distance(a, b)) < 1e-9
        numpy_us = per_call_us(lambda a=a, b=b: outline_distance(a, b), repeats)
        compiled_us = per_call_us(lambda a=a, b=b: compiled_outline_distance(a, b), repeats)
        print(f'  {name:<30} {numpy_us:>8.1f} {compiled_us:>9.1f} {numpy_us / compiled_us:>5.1f}x')


def measure_pipeline(frames: int) -> None:
    from builtin_interfaces.msg import Time
    from std_msgs.msg import Header

    from fma_sim_camera.messages import image_message
    from fma_sim_camera.world import World
    from grasp_vision_snakes import pipeline as pipeline_module
    from grasp_vision_snakes.algorithm import contacts, tracker
    from grasp_vision_snakes.track_bag import build_pipeline
    sys.path.insert(0, str(BENCH))
    from live_loop import replay_frames

    parts = [('decoding', pipeline_module, 'image_message_to_rgb'),
             ('image motion', tracker, 'estimate_motion'),
             ('features', tracker, 'compute_feature_maps'),
             ('fit', tracker, 'fit_snakes'),
             ('judgement', tracker.SnakeTracker, '_judge'),
             ('sub-pixel outline', tracker.SnakeTracker, '_refine'),
             ('tracker (all of it)', tracker.SnakeTracker, 'process'),
             ('contacts', contacts.ContactMonitor, 'add_frame'),
             ('status message', pipeline_module, 'status_message'),
             ('the frame (track)', pipeline_module.TrackingPipeline, 'track'),
             ('polygon bytes', pipeline_module, 'polygon_stamped_bytes')]
    spent: dict[str, list[float]] = {label: [] for label, _, _ in parts}
    originals = [(owner, name, getattr(owner, name)) for _, owner, name in parts]

    looks = (('flat', 'grasp_extract_tracker.yaml'),
             ('realistic', 'grasp_extract_realistic_tracker.yaml'))
    from_scenario = World.from_scenario
    try:
        for label, owner, name in parts:
            setattr(owner, name, timed(getattr(owner, name), spent[label]))
        for look, params in looks:
            World.from_scenario = classmethod(  # type: ignore[method-assign]
                lambda cls, *args, look=look, **kwargs: from_scenario(
                    *args, **{**kwargs, 'look': look}))
            pipeline, _ = build_pipeline(argparse.Namespace(
                params=WORKSPACE / 'bags' / params, init=None, kernel=None, pairs=[]))
            _, images = replay_frames(frames)
            messages = [image_message(image, Header(stamp=Time(sec=index + 1),
                                                    frame_id='camera'))
                        for index, image in enumerate(images)]
            for message in messages[:20]:  # settled, compiled
                pipeline.track(message)
            for record in spent.values():
                record.clear()
            for message in messages[20:]:
                frame = pipeline.track(message)
                assert frame.serialized_polygons  # after track(), as the node after its listeners
            counted = len(messages) - 20
            points = {n: len(o) for n, o in frame.outlines.items()}
            print(f'pipeline, {look} look, {counted} frames of grasp_extract at 640x480 '
                  f'(outline points {points}), ms a frame (mean)')
            for label, _, _ in parts:
                print(f'  {label:<22} {sum(spent[label]) / counted * 1e3:7.3f}')
    finally:
        World.from_scenario = from_scenario  # type: ignore[method-assign]
        for owner, name, function in originals:
            setattr(owner, name, function)


SUBSCRIBER = '''
import resource, sys, time
import rclpy
from sensor_msgs.msg import Image
from grasp_runtime.allocator import keep_freed_memory
from grasp_runtime.node_main import fastest_executor
from grasp_runtime.qos import LATEST_FRAME
if sys.argv[1] == 'kept':
    assert keep_freed_memory(), 'not glibc, or MALLOC_*_ set'
rclpy.init()
node = rclpy.create_node('loop_costs_subscriber')
taken = []
node.create_subscription(Image, 'loop_costs/image', lambda m: taken.append(len(m.data)),
                         LATEST_FRAME)
executor, _ = fastest_executor()
executor.add_node(node)
started = time.monotonic()
while not taken and time.monotonic() - started < 20:
    executor.spin_once(timeout_sec=0.1)
before, count = resource.getrusage(resource.RUSAGE_SELF), len(taken)
started = time.monotonic()
while time.monotonic() - started < 3.0:
    executor.spin_once(timeout_sec=0.1)
after, count = resource.getrusage(resource.RUSAGE_SELF), len(taken) - count
cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
print(count, cpu / max(count, 1) * 1e3)
'''

PUBLISHER = '''
import time
import numpy as np, rclpy
from sensor_msgs.msg import Image
from std_msgs.msg import Header
from fma_sim_camera.messages import image_message
from grasp_runtime.qos import IMAGES
rclpy.init()
node = rclpy.create_node('loop_costs_publisher')
publisher = node.create_publisher(Image, 'loop_costs/image', IMAGES)
deadline = time.monotonic() + 20
while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
    time.sleep(0.05)
time.sleep(1.0)
frame = (np.random.default_rng(0).random((480, 640, 3)) * 255).astype(np.uint8)
message = None
for _ in range(300):
    message = image_message(frame, Header(frame_id='camera'), message)
    publisher.publish(message)
    time.sleep(1 / 60)
'''


def loopback_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ('MALLOC_MMAP_THRESHOLD_', 'MALLOC_TRIM_THRESHOLD_')}
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


def run_pair(measured: list[str], other: list[str], env: dict[str, str]) -> str:
    """Run the Python programs ``measured`` (its standard output is returned) and ``other``
    (``-c`` arguments) side by side; both are ended, however it goes."""
    measuring = subprocess.Popen([sys.executable, '-c', *measured], env=env,
                                 stdout=subprocess.PIPE, text=True)
    helper = subprocess.Popen([sys.executable, '-c', *other], env=env)
    try:
        out, _ = measuring.communicate(timeout=60)
    finally:
        for child in (measuring, helper):
            if child.poll() is None:
                child.kill()
            child.wait(timeout=10)
    return out


def measure_receive() -> None:
    from grasp_common.dds import reserve_domain_id

    env = loopback_env()
    print('a subscriber of 640x480 rgb8 frames at 60 Hz, CPU ms a frame taken')
    with reserve_domain_id() as domain:
        env['ROS_DOMAIN_ID'] = str(domain)
        for allocator in ('glibc default', 'kept'):
            out = run_pair([SUBSCRIBER, allocator], [PUBLISHER], env)
            count, cpu_ms = out.split()
            label = 'keep_freed_memory()' if allocator == 'kept' else allocator
            print(f'  {label:<22} {float(cpu_ms):6.2f} ms ({count} frames)')


POLYGON_SUBSCRIBER = '''
import sys, time
import rclpy
from geometry_msgs.msg import PolygonStamped
rclpy.init()
node = rclpy.create_node('loop_costs_polygon_subscriber')
node.create_subscription(PolygonStamped, 'loop_costs/polygon', lambda m: None, 10)
deadline = time.monotonic() + float(sys.argv[1])
while time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
'''

POLYGON_PUBLISHER = '''
import time
import numpy as np, rclpy
from geometry_msgs.msg import PolygonStamped
from std_msgs.msg import Header
from grasp_common.polygon_wire import polygon_stamped_bytes
from grasp_vision_snakes.messages import polygon_message
rclpy.init()
node = rclpy.create_node('loop_costs_polygon_publisher')
publisher = node.create_publisher(PolygonStamped, 'loop_costs/polygon', 10)
deadline = time.monotonic() + 20
while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
    time.sleep(0.05)
time.sleep(1.0)
angle = np.linspace(0.0, 2 * np.pi, 84, endpoint=False)
points = np.column_stack([300 + 40 * np.cos(angle), 200 + 60 * np.sin(angle)])
header = Header(frame_id='camera')
ways = {'message': lambda: publisher.publish(polygon_message(points, header)),
        'bytes': lambda: publisher.publish(polygon_stamped_bytes(points, header))}
spent = dict.fromkeys(ways, 0.0)
for _ in range(300):
    for way, send in ways.items():
        started = time.thread_time()
        send()
        spent[way] += time.thread_time() - started
        time.sleep(1 / 120)
print(' '.join(f'{way}={seconds / 300 * 1e3:.3f}' for way, seconds in spent.items()))
'''


def measure_polygon() -> None:
    from grasp_common.dds import reserve_domain_id

    env = loopback_env()
    print('a publisher of PolygonStamped (84 points) to a subscriber in another process, '
          'CPU ms a polygon')
    with reserve_domain_id() as domain:
        env['ROS_DOMAIN_ID'] = str(domain)
        out = run_pair([POLYGON_PUBLISHER], [POLYGON_SUBSCRIBER, '40'], env)
    figures = dict(item.split('=') for item in out.split())
    print(f'  Point32 message, published   {float(figures["message"]):6.3f} ms')
    print(f'  CDR bytes, published raw     {float(figures["bytes"]):6.3f} ms')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--parts', nargs='+', choices=PARTS, default=list(PARTS))
    parser.add_argument('--frames', type=int, default=150, help='frames per look (pipeline)')
    parser.add_argument('--repeats', type=int, default=2000, help='calls per case (distance)')
    args = parser.parse_args()
    if 'distance' in args.parts:
        measure_distance(args.repeats)
    if 'pipeline' in args.parts:
        measure_pipeline(args.frames)
    if 'receive' in args.parts:
        measure_receive()
    if 'polygon' in args.parts:
        measure_polygon()


if __name__ == '__main__':
    main()
