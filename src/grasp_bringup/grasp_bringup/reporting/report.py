"""report: a recorded run of the graph as report.md, PNG figures, figures.json and a video.

    report BAG [BAG ...] [--output DIR] [--threshold PX] [--no-video]

Each BAG (a rosbag2 directory, a directory of .mcap files, or a bare .mcap, as recorded by
``demo`` or ``bag_record``) gets its report: ``report.md``, ``figures.json``, the phase
timeline, distances per pair and chamber pressures with the phases shaded, tracking against
ground truth over time, a snapshot of the frame with snakes and ground truth at each phase
change, and ``debug.mp4`` (H.264, see :mod:`~grasp_bringup.reporting.video`; the tracker's
debug picture of every frame: recorded ``/snakes/debug_image`` if the bag has it, otherwise
drawn from the recorded frames, raw or compressed, and snakes the way the tracker draws it).
A bag named ``bag`` (the demo's layout) is reported into the directory that holds it, any
other into ``<BAG>-report/``; ``--output`` says where instead. With several bags,
``--output`` (default: the directory holding their reports) also gets a ``report.md`` and
``figures.json`` of all of them together. No ROS is needed: the bag is decoded with rosbags.
Exit status: 0 written, 2 bad arguments or an unreadable bag.
"""

from __future__ import annotations

import argparse
import bisect
from collections.abc import Callable, Sequence
import json
import os
from pathlib import Path
import sys

import numpy as np

from grasp_bags.records import BagError
from grasp_bringup.reporting import plots
from grasp_bringup.reporting.bag_data import RunData, iter_images, load_run
from grasp_bringup.reporting.figures import CONTACT_THRESHOLD_PX, combine, compute
from grasp_bringup.reporting.machine_load import combine_loads, read_load, short
from grasp_bringup.reporting.text import scenario_markdown, summary_markdown
from grasp_bringup.reporting.video import VideoWriter, find_encoder

DEBUG_IMAGE_TOPIC = '/snakes/debug_image'


def default_output(bag: Path) -> Path:
    bag = Path(bag)
    return bag.parent if bag.name == 'bag' else bag.parent / f'{bag.name}-report'


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _phase_at(data: RunData, time_ns: int) -> str:
    times = [t for t, _ in data.phases]
    index = bisect.bisect_right(times, time_ns) - 1
    return data.phases[index][1] if index >= 0 else 'idle'


def _snapshot_stamps(data: RunData, image_stamps: Sequence[int]) -> list[tuple[int, int, str]]:
    """(image stamp, change log time, phase) for each phase change: the last frame taken
    before the change (the one that caused it), else the first one after."""
    out = []
    for log_ns, phase in data.phases:
        index = bisect.bisect_right(image_stamps, log_ns) - 1
        if index < 0 and image_stamps:
            index = 0
        if index >= 0:
            out.append((image_stamps[index], log_ns, phase))
    return out


def _frame_overlay(data: RunData, stamp: int) -> tuple[dict, dict, dict]:
    snakes = {name: track.by_stamp.get(stamp, (0, None))[1] for name, track in data.snakes.items()}
    truth = {name: track.by_stamp[stamp][1] for name, track in data.truth.items()
             if stamp in track.by_stamp}
    return snakes, data.tracker_levels.get(stamp, {}), truth


def _images(data: RunData, out_dir: Path, origin: int, video: bool, fps: float,
            say: Callable[[str], None]
            ) -> tuple[list[tuple[str, str]], str | None, str, str | None]:
    """Snapshots at the phase changes and the MP4; (snapshots, video file, note, sheet)."""
    if data.camera_topic is None:
        return [], None, 'not written: the bag has no camera images', None
    image_stamps = sorted(data.image_stamps)
    wanted = _snapshot_stamps(data, image_stamps)
    by_stamp: dict[int, list[tuple[int, str]]] = {}
    for stamp, log_ns, phase in wanted:
        by_stamp.setdefault(stamp, []).append((log_ns, phase))
    snapshots: list[tuple[str, str]] = []
    pictures: list[np.ndarray] = []
    recorded_debug = DEBUG_IMAGE_TOPIC in data.topics and data.counts.get(DEBUG_IMAGE_TOPIC)
    writer, no_video = None, 'not written (--no-video)'
    if video:
        encoder, found = find_encoder()
        if encoder is None:
            no_video = f'not written: {found}'
            say(f'report: no video: {found}; the rest of the report is written')
        else:
            writer = VideoWriter(out_dir / 'debug', fps, encoder)
    stamps = None if video and not recorded_debug else set(by_stamp)
    for stamp, _, rgb in iter_images(data.path, data.camera_topic, stamps):
        snakes, levels, truth = _frame_overlay(data, stamp)
        seconds = (stamp - origin) / 1e9
        if writer is not None and not recorded_debug:
            caption = f'{seconds:6.2f} s  {_phase_at(data, stamp)}'
            writer.write(plots.debug_frame(rgb, snakes, levels, None, caption))
        for log_ns, phase in by_stamp.get(stamp, []):
            caption = f'{(log_ns - origin) / 1e9:.2f} s: {phase} (frame at {seconds:.2f} s)'
            picture = plots.debug_frame(rgb, snakes, levels, truth, caption)
            name = f'snapshot_{len(snapshots):02d}_{phase}.png'
            plots.save_rgb(out_dir / name, picture)
            snapshots.append((caption, name))
            pictures.append(picture)
    if writer is not None and recorded_debug:
        for stamp, _, rgb in iter_images(data.path, DEBUG_IMAGE_TOPIC):
            writer.write(plots.debug_frame(rgb, {}, {}, None,
                                           f'{(stamp - origin) / 1e9:6.2f} s  '
                                           f'{_phase_at(data, stamp)}'))
    sheet = plots.contact_sheet(pictures)
    sheet_name = None
    if sheet is not None:
        sheet_name = 'snapshots.png'
        plots.save_rgb(out_dir / sheet_name, sheet)
    if writer is None:
        return snapshots, None, no_video, sheet_name
    if not writer.close():
        say(f'report: no video: {writer.error}; the rest of the report is written')
        return snapshots, None, f'not written: {writer.error}', sheet_name
    source = ('the recorded /snakes/debug_image' if recorded_debug else
              f'drawn from the recorded camera frames ({data.camera_topic}) and snakes as the '
              'tracker draws its debug image (/snakes/debug_image itself was not recorded)')
    return (snapshots, writer.path.name,
            f'{writer.frames} frames at {fps:g} fps, {writer.encoder.codec} '
            f'({writer.encoder.name}), {source}', sheet_name)


def write_scenario_report(bag: Path, out_dir: Path | None = None,
                          threshold: float = CONTACT_THRESHOLD_PX, video: bool = True,
                          say: Callable[[str], None] = print) -> tuple[str, dict, dict, Path]:
    """Report one bag; ``(name, figures, details, report.md path)``."""
    bag = Path(bag)
    out_dir = Path(out_dir) if out_dir is not None else default_output(bag)
    out_dir.mkdir(parents=True, exist_ok=True)
    data = load_run(bag)
    figures, details = compute(data, threshold)
    figures['load'] = read_load(bag)  # what the machine was doing meanwhile
    name = data.scenario or (bag.parent.name if bag.name == 'bag' else bag.name)
    if data.scenario and data.look not in (None, 'flat'):
        name = f'{name} ({data.look})'  # the looks side by side in one report
    origin = data.start_ns() or 0
    end = max([*data.states.log_ns, *(t for t, _ in data.phases),
               *data.image_stamps.values()], default=origin)
    parts = details['segments']
    pictures: dict[str, str] = {}
    if parts:
        plots.timeline(parts, origin, end, out_dir / 'timeline.png', f'{name}: phases')
        pictures['timeline'] = 'timeline.png'
    if data.contacts.log_ns or data.states.log_ns:
        plots.distances_and_pressures(data, parts, origin, end, out_dir / 'distances.png',
                                      threshold, f'{name}: distances, pressures, arm')
        pictures['distances'] = 'distances.png'
    series = {k: v[:3] for k, v in details['tracking_series'].items() if len(v[0])}
    if series:
        plots.tracking_over_time(series, parts, origin, end, out_dir / 'tracking.png',
                                 f'{name}: snakes against ground truth')
        pictures['tracking'] = 'tracking.png'
    fps = details['rate']['camera_fps'] or figures['fps'] or 30.0
    snapshots, video_file, video_note, sheet = _images(data, out_dir, origin, video,
                                                       round(fps), say)
    if sheet:
        pictures['sheet'] = sheet
    final_reason = ''
    if data.supervisor:
        final_reason = data.supervisor[-1][3].get('reason', '') or data.supervisor[-1][2]
    meta = {'bag': os.path.relpath(bag, out_dir), 'duration_s': (end - origin) / 1e9,
            'messages': sum(data.counts.values()), 'seed': data.seed,
            'final_reason': final_reason, 'notes': data.notes,
            'camera_topic': data.camera_topic, 'camera_frames': len(data.image_stamps)}
    text = scenario_markdown(name, figures, details, meta, pictures, snapshots, video_file,
                             video_note)
    (out_dir / 'report.md').write_text(text)
    document = {**figures, 'details': {
        'phases': details['phases'], 'tracking': details['tracking'],
        'contact_onsets': details['contact_onsets'], 'rate': details['rate'],
        'latency_ms': details['latency'], 'latency_source': details['latency_source'],
        'contact_threshold_px': threshold, 'bag': str(bag)}}
    (out_dir / 'figures.json').write_text(json.dumps(_jsonable(document), indent=2) + '\n')
    return name, figures, details, out_dir / 'report.md'


def write_reports(bags: Sequence[Path], out_dir: Path | None = None,
                  threshold: float = CONTACT_THRESHOLD_PX, video: bool = True,
                  say: Callable[[str], None] = print, joint: bool | None = None) -> list[str]:
    """Report each bag, and (with several, or ``joint``) all of them together in
    ``out_dir``; the summary lines. A single bag without ``joint`` is reported into
    ``out_dir`` itself."""
    joint = len(bags) > 1 if joint is None else joint
    runs, links = [], []
    single_out = out_dir if not joint else None
    for bag in bags:
        name, figures, details, path = write_scenario_report(bag, single_out, threshold, video,
                                                             say)
        runs.append((name, figures, details))
        links.append((name, path))
    lines = []
    for name, figures, _ in runs:
        lines.append(_summary_line(name, figures))
    if joint and runs:
        target = Path(out_dir) if out_dir is not None else Path(
            os.path.commonpath([str(p.parent.parent) for _, p in links]))
        target.mkdir(parents=True, exist_ok=True)
        combined = combine(runs)
        combined['load'] = combine_loads([figures['load'] for _, figures, _ in runs])
        (target / 'figures.json').write_text(json.dumps(_jsonable(combined), indent=2) + '\n')
        (target / 'report.md').write_text(summary_markdown(
            combined, [(n, os.path.relpath(p, target)) for n, p in links]))
        lines.append(_summary_line('all', combined))
    return lines


def _summary_line(name: str, figures: dict) -> str:
    worst_iou = min((t['iou_mean'] for t in figures['tracking'].values()
                     if t['iou_mean'] is not None), default=None)
    worst_px = max((t['boundary_px_mean'] for t in figures['tracking'].values()
                    if t['boundary_px_mean'] is not None), default=None)
    latency = figures['latency_ms']
    return (f'report: {name}: {"success" if figures["success"] else "FAILED"}; IoU ≥ {worst_iou}, '
            f'boundary ≤ {worst_px} px, contact delay {figures["contact_delay_frames"]} frames, '
            f'{figures["fps"]} fps, {figures["dropped_frames"]} dropped, latency median '
            f'{latency["median"]} ms p95 {latency["p95"]} ms, load {short(figures.get("load"))}')


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='report', description=__doc__.split('\n\n')[0])
    p.add_argument('bags', nargs='+', type=Path, metavar='BAG', help='recorded runs')
    p.add_argument('--output', '-o', type=Path, default=None,
                   help='where the report goes (default: beside a bag named "bag", else '
                        'BAG-report/; with several bags, where the joint report goes)')
    p.add_argument('--threshold', type=float, default=CONTACT_THRESHOLD_PX,
                   help='contact distance in px (default 1.0, the supervisor\'s)')
    p.add_argument('--no-video', action='store_true',
                   help='write no debug.mp4 (faster)')
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(sys.argv[1:] if argv is None else argv)
    if not args.threshold > 0:
        print('report: error: --threshold must be positive', file=sys.stderr)
        return 2
    try:
        lines = write_reports(args.bags, args.output, args.threshold, not args.no_video)
    except BagError as error:
        print(f'report: error: {error}', file=sys.stderr)
        return 2
    for line in lines:
        print(line)
    return 0


if __name__ == '__main__':
    sys.exit(main())
