"""track_bag: run the snake tracker and the contact monitor over a bag, offline.

    track_bag BAG [--image-topic /camera/image_raw] [--init INIT.yaml] [--params FILE]
              [--kernel auto|numba|numpy] --output OUT_BAG [--debug-image] [--pairs a|b ...]
              [--overwrite]

The same code as the nodes (``TrackingPipeline``, ``ContactMonitor``, the same message
builders) without DDS: frames are read, tracked and written as fast as they decode. OUT_BAG
is a rosbag2 MCAP directory with ``/snakes/<object>``, ``/snakes/status`` and ``/contacts``
(and ``/snakes/debug_image``), each message at the log time of its image and stamped like it.
Exit status: 0 done, 1 the input turned out corrupt part-way (the output holds what came
before), 2 bad arguments or an unreadable input.
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path
import sys
import time

from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CompressedImage, Image
import yaml

from grasp_bags.reader import BagReader
from grasp_bags.records import BagError
from grasp_bags.writer import BagWriter
from grasp_vision_snakes.algorithm.greedy import KERNELS
from grasp_vision_snakes.algorithm.track_status import TrackLevel
from grasp_vision_snakes.image_codec import ImageDecodeError
from grasp_vision_snakes.parameters import SPEC_BY_NAME, object_spec, tracker_parameters
from grasp_vision_snakes.pipeline import TrackingPipeline

NODE_ONLY_PARAMETERS = {'objects', 'image_transport', 'publish_debug_image', 'publish_contacts',
                        'pairs', 'niceness', 'realtime_priority'}
IMAGE_TYPES = {'sensor_msgs/msg/Image': Image, 'sensor_msgs/msg/CompressedImage': CompressedImage}


class UsageError(ValueError):
    pass


def _installed_params_file() -> Path | None:
    try:
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory('grasp_vision_snakes')) / 'config' / \
            'snake_tracker.yaml'
        return path if path.is_file() else None
    except (ImportError, LookupError, ValueError):
        return None


def _flatten(values: dict, prefix: str = '') -> dict:
    """{'loss': {'min_area_px': 3}} → {'loss.min_area_px': 3}, as ROS names them."""
    flat = {}
    for key, value in values.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f'{prefix}{key}.'))
        else:
            flat[f'{prefix}{key}'] = value
    return flat


def load_tracker_yaml(path: Path) -> dict:
    """The ``ros__parameters`` of the first node in a ROS 2 parameter file, flattened."""
    try:
        document = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as error:
        raise UsageError(f'{path}: cannot read parameters: {error}') from None
    for node in document.values() if isinstance(document, dict) else []:
        if isinstance(node, dict) and isinstance(node.get('ros__parameters'), dict):
            return _flatten(node['ros__parameters'])
    raise UsageError(f'{path}: no "<node>: ros__parameters:" section')


def load_init_yaml(path: Path) -> dict[str, dict]:
    """INIT.yaml: ``objects: {name: {polygon: [[x, y], ...], color_range: [...],
    appearance: auto | histogram | hsv_box}}``."""
    try:
        document = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as error:
        raise UsageError(f'{path}: cannot read: {error}') from None
    objects = document.get('objects') if isinstance(document, dict) else None
    if not isinstance(objects, dict) or not objects:
        raise UsageError(f'{path}: needs "objects:" mapping names to {{polygon: ...}}')
    return {str(name): (value or {}) for name, value in objects.items()}


def build_pipeline(args: argparse.Namespace) -> tuple[TrackingPipeline, list[str]]:
    params_file = args.params or _installed_params_file()
    values = load_tracker_yaml(params_file) if params_file else {}
    init = load_init_yaml(args.init) if args.init else {}
    # The installed defaults describe the simulator's objects: with --init, only a file the
    # user names may add colours to INIT.yaml's objects.
    object_values = values if (args.params or not init) else {}
    names = list(init) or list(values.get('objects') or [])
    if not names:
        raise UsageError('no objects: give --init INIT.yaml, or --params with "objects"')
    specs = []
    for name in names:
        given = init.get(name, {})
        polygon = given.get('polygon') if isinstance(given, dict) else None
        colour = (given.get('color_range') if isinstance(given, dict) else None) \
            or object_values.get(f'{name}.color_range')
        if polygon is None and not init:
            polygon = object_values.get(f'{name}.polygon')
        appearance = (given.get('appearance') if isinstance(given, dict) else None) \
            or object_values.get(f'{name}.appearance')
        try:
            specs.append(object_spec(name, polygon, colour, appearance))
        except ValueError as error:
            raise UsageError(str(error)) from None
    tuning = {k: v for k, v in values.items() if k in SPEC_BY_NAME}
    if args.kernel:
        tuning['kernel'] = args.kernel
    configured = set(names) | set(values.get('objects') or [])
    for key in sorted(set(values) - set(tuning) - NODE_ONLY_PARAMETERS):
        if key.split('.', 1)[0] not in configured:
            print(f'track_bag: ignoring unknown parameter {key!r} of {params_file}',
                  file=sys.stderr)
    try:
        params = tracker_parameters(tuning)
    except ValueError as error:
        raise UsageError(f'{params_file}: {error}') from None
    pairs = (getattr(args, 'pairs', None) or []) if len(names) > 1 else None
    try:
        return TrackingPipeline(specs, params, pairs), names
    except ValueError as error:  # a pair of objects that are not tracked
        raise UsageError(f'--pairs: {error}') from None


def choose_image_topic(reader: BagReader, requested: str | None) -> tuple[str, type]:
    images = [t for t in reader.topics if t.msgtype in IMAGE_TYPES]
    if requested:
        topic = requested if requested.startswith('/') else '/' + requested
        match = [t for t in images if t.topic == topic]
        if not match:
            known = ', '.join(f'{t.topic} ({t.msgtype})' for t in reader.topics) or 'none'
            raise UsageError(f'{reader.path}: no image topic {topic}; topics: {known}')
        return topic, IMAGE_TYPES[match[0].msgtype]
    if len(images) != 1:
        found = ', '.join(t.topic for t in images) or 'none'
        raise UsageError(
            f'{reader.path}: choose an image topic with --image-topic (found: {found})'
        )
    return images[0].topic, IMAGE_TYPES[images[0].msgtype]


def run(args: argparse.Namespace) -> int:
    pipeline, names = build_pipeline(args)
    reader = BagReader(args.bag)
    topic, image_type = choose_image_topic(reader, args.image_topic)
    total = next(t.count for t in reader.topics if t.topic == topic)
    levels = {name: Counter() for name in names}
    closest: dict[str, float] = {}
    frames = decode_errors = 0
    truncated: str | None = None
    started = time.perf_counter()
    progress = _progress(total, args.quiet)
    with BagWriter(args.output, overwrite=args.overwrite) as out:
        try:
            for raw in reader.messages([topic]):
                try:
                    image = deserialize_message(raw.data, image_type)
                    frame = pipeline.track(image, debug_image=args.debug_image)
                except (ImageDecodeError, ValueError, TypeError, RuntimeError) as error:
                    # rclpy raises RMWError (a RuntimeError) for CDR that does not decode
                    decode_errors += 1
                    if decode_errors <= 5:
                        progress.write(f'skipped a frame at {raw.log_time_ns} ns: {error}')
                    progress.update()
                    continue
                frames += 1
                t = raw.log_time_ns
                for name, polygon in frame.serialized_polygons.items():
                    out.write(f'/snakes/{name}', 'geometry_msgs/msg/PolygonStamped', t, polygon)
                out.write('/snakes/status', 'diagnostic_msgs/msg/DiagnosticArray', t,
                          serialize_message(frame.status))
                if frame.debug_image is not None:
                    out.write('/snakes/debug_image', 'sensor_msgs/msg/Image', t,
                              serialize_message(frame.debug_image))
                for result in frame.results:
                    levels[result.name][result.level] += 1
                if frame.contacts is not None:
                    out.write('/contacts', 'sensor_msgs/msg/JointState', t,
                              serialize_message(frame.contacts))
                    for pair, distance in zip(frame.contacts.name, frame.contacts.position,
                                              strict=True):
                        closest[pair] = min(closest.get(pair, 1e9), distance)
                progress.update()
        except BagError as error:
            truncated = str(error)
        if reader.warnings and truncated is None:
            truncated = '; '.join(reader.warnings)
        counts = dict(out.counts)
    progress.close()
    for note in reader.notes:
        print(f'track_bag: note: {note}', file=sys.stderr)
    elapsed = time.perf_counter() - started
    _summary(args, topic, frames, decode_errors, elapsed, levels, closest, counts, truncated)
    return 1 if truncated else 0


class _NoProgress:
    def update(self, n: int = 1) -> None:
        pass

    def write(self, text: str) -> None:
        print(text, file=sys.stderr)

    def close(self) -> None:
        pass


def _progress(total: int, quiet: bool):
    if quiet:
        return _NoProgress()
    from tqdm import tqdm

    return tqdm(total=total, unit='frame', desc='track_bag', file=sys.stderr)


def _summary(args, topic, frames, decode_errors, elapsed, levels, closest, counts,
             truncated) -> None:
    rate = frames / elapsed if elapsed > 0 else 0.0
    print(f'track_bag: {frames} frames of {topic} in {elapsed:.2f} s ({rate:.1f} frames/s), '
          f'{decode_errors} skipped')
    for name, counter in levels.items():
        print(f'  {name}: tracking {counter[TrackLevel.OK]}, degraded {counter[TrackLevel.WARN]},'
              f' lost {counter[TrackLevel.ERROR]}')
    for pair, distance in sorted(closest.items()):
        print(f'  {pair}: closest {distance:.2f} px')
    print(f'  wrote {args.output}: ' + ', '.join(f'{t} {n}' for t, n in sorted(counts.items())))
    if truncated:
        print(f'track_bag: input ended early: {truncated}', file=sys.stderr)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='track_bag', description=__doc__.split('\n\n')[0])
    p.add_argument('bag', type=Path, help='rosbag2 directory or .mcap file')
    p.add_argument('--image-topic', help='image topic (default: the only image topic)')
    p.add_argument('--init', type=Path, help='INIT.yaml with each object\'s polygon on the '
                   'first frame (without it: automatic from colour)')
    p.add_argument('--params', type=Path, help='snake_tracker parameter file (default: the '
                   'installed config/snake_tracker.yaml)')
    p.add_argument('--kernel', choices=KERNELS, help='what runs the greedy fit (default: the '
                   'parameter file\'s kernel, else auto: numba when it imports, else numpy)')
    p.add_argument('--output', '-o', type=Path, required=True, help='result bag directory')
    p.add_argument('--debug-image', action='store_true', help='also write /snakes/debug_image')
    p.add_argument('--pairs', nargs='*', help='contact pairs "a|b" (default: all pairs)')
    p.add_argument('--overwrite', action='store_true', help='replace an existing output')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return run(args)
    except (UsageError, BagError) as error:
        print(f'track_bag: {error}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('track_bag: interrupted; no output written', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
