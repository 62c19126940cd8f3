#!/usr/bin/env python3
"""How many 640x480 rgb8 frames a best-effort subscriber in another process receives.

Runs the same publisher twice, with and without the workspace's Fast DDS shared-memory
profile, and prints received/sent and the median and p95 latency (stamp to receipt).

    source tools/env.sh && python bench/dds_frames.py [--frames 150] [--rate 30]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
from pathlib import Path
import subprocess
import sys
import time

import numpy as np

from grasp_common.dds import apply_dds_defaults, reserve_domain_id

WORKSPACE = Path(__file__).resolve().parents[1]
PROFILE = WORKSPACE / 'src' / 'grasp_bringup' / 'config' / 'fastdds_shm.xml'
TOPIC = '/bench/image'


def publish(frames: int, rate: float, width: int, height: int) -> None:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Image

    rclpy.init()
    node = rclpy.create_node('bench_image_publisher')
    publisher = node.create_publisher(
        Image, TOPIC, QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
    )
    deadline = time.monotonic() + 20.0
    while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.5)  # let discovery settle on both sides
    message = Image(height=height, width=width, encoding='rgb8', step=width * 3)
    message.data = np.random.default_rng(0).integers(0, 255, height * width * 3, np.uint8).tobytes()
    period = 1.0 / rate
    start = time.monotonic()
    for index in range(frames):
        while time.monotonic() < start + index * period:
            time.sleep(0.0005)
        message.header.stamp = node.get_clock().now().to_msg()
        message.header.frame_id = str(index)
        publisher.publish(message)
    time.sleep(1.0)
    node.destroy_node()
    rclpy.shutdown()


def subscribe(frames: int, rate: float, width: int, height: int, common: list[str]) -> dict:
    """Start the publisher in a child process and count what arrives here."""
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from rclpy.time import Time
    from sensor_msgs.msg import Image

    rclpy.init()
    node = rclpy.create_node('bench_image_subscriber')
    latencies: list[float] = []
    node.create_subscription(
        Image,
        TOPIC,
        lambda m: latencies.append(
            (node.get_clock().now().nanoseconds - Time.from_msg(m.header.stamp).nanoseconds) / 1e6
        ),
        qos_profile_sensor_data,
    )
    child = subprocess.Popen([sys.executable, __file__, '--publish', *common])
    try:
        deadline = time.monotonic() + frames / rate + 30.0
        while child.poll() is None and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.01)
    finally:
        if child.poll() is None:
            child.kill()
        child.wait()
        node.destroy_node()
        rclpy.shutdown()
    lat = np.array(latencies) if latencies else np.array([np.nan])
    return {
        'received': len(latencies),
        'sent': frames,
        'latency_ms_median': round(float(np.median(lat)), 2),
        'latency_ms_p95': round(float(np.percentile(lat, 95)), 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--publish', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--frames', type=int, default=150)
    parser.add_argument('--rate', type=float, default=30.0)
    parser.add_argument('--width', type=int, default=640)
    parser.add_argument('--height', type=int, default=480)
    parser.add_argument('--subscribe', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args()
    common = ['--frames', str(args.frames), '--rate', str(args.rate),
              '--width', str(args.width), '--height', str(args.height)]
    if args.publish:
        publish(args.frames, args.rate, args.width, args.height)
        return
    if args.subscribe:
        print(json.dumps(subscribe(args.frames, args.rate, args.width, args.height, common)))
        return

    base = dict(os.environ)
    apply_dds_defaults(base)  # loopback discovery; the profile is set per mode below
    reservation = contextlib.ExitStack()  # held until the process exits
    if not base.get('ROS_DOMAIN_ID'):
        base['ROS_DOMAIN_ID'] = str(reservation.enter_context(reserve_domain_id()))
    results = {}
    for mode in ('without', 'with'):
        env = {k: v for k, v in base.items() if 'DEFAULT_PROFILES_FILE' not in k}
        if mode == 'with':
            env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(PROFILE)
            env['FASTDDS_DEFAULT_PROFILES_FILE'] = str(PROFILE)
        # One rclpy context per run: each run in its own interpreter.
        out = subprocess.run(
            [sys.executable, __file__, '--subscribe', *common],
            env=env, capture_output=True, text=True, timeout=args.frames / args.rate + 90,
        )
        if out.returncode != 0:
            raise SystemExit(f'{mode} profile run failed:\n{out.stderr[-2000:]}')
        results[f'{mode}_shm_profile'] = json.loads(out.stdout.strip().splitlines()[-1])
    print(f'{args.width}x{args.height} rgb8 at {args.rate:g} Hz, best-effort subscriber, '
          f'reliable publisher, two processes')
    print(f'{"profile":<22} {"received":>10} {"median ms":>10} {"p95 ms":>8}')
    for name, r in results.items():
        print(f'{name:<22} {r["received"]:>5}/{r["sent"]:<4} {r["latency_ms_median"]:>10} '
              f'{r["latency_ms_p95"]:>8}')
    print(json.dumps(results))


if __name__ == '__main__':
    main()
