"""The figures of a run, computed from its recorded messages (no ROS here).

* **phases**: from ``/supervisor/phase`` (log times) and ``/supervisor/status`` (attempts):
  each task once, in order, with the time spent in it, how many attempts it took and whether
  the run went on from it (``ok``).
* **tracking**: each snake against the simulator's ground truth of the same frame (same
  stamp): intersection over union (polygons rasterised 4× finer than the pixels) and the mean
  distance of the snake's points to the true outline (``boundary_px``), averaged over the
  frames from the start of the first task on (the snakes' start-up settling excluded).
* **contact delay**: for every pair whose true outlines come to touch (distance below the
  contact threshold, 1 px, as the supervisor decides), the frames between the first frame
  that truly touches and the first frame ``/contacts`` says so (positive: late).
* **frame rate and dropped frames**: the frames the tracker processed (``/snakes/status``,
  snakes, contacts, by stamp) per second, and the camera frames (ground truth and image
  stamps) within that span that it never processed.
* **latency**: from each camera frame's stamp to the first valve command carrying it
  (re-sent keep-alive commands with an old stamp are not counted), at the time the
  middleware received it in the demo's probe (``latency_probe.json`` beside the bag) or,
  for a bag without one, when the recorder received it: an upper bound, since the
  recorder's own delay (``recorder`` in the details, measured on the ground truth, which the
  camera publishes with each frame) adds to it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
import contextlib
from dataclasses import dataclass

import numpy as np

from grasp_bringup.reporting.bag_data import RunData
from grasp_common.collision import outline_distance
from grasp_common.polygons import points_in_polygon
from grasp_vision_snakes.algorithm.segmentation_scores import boundary_distances, iou

TERMINAL = ('done', 'failed', 'aborted')
NOT_TASKS = ('idle', *TERMINAL)
CONTACT_THRESHOLD_PX = 1.0
IOU_SUPERSAMPLE = 4


@dataclass(frozen=True)
class Segment:
    """One stay in a phase: [start, end) in log time; ``next`` is where it went."""

    name: str
    start_ns: int
    end_ns: int | None
    next: str | None
    attempt: int
    reason: str  # of the transition out of it


def polygon_iou(a: np.ndarray, b: np.ndarray, supersample: int = IOU_SUPERSAMPLE) -> float:
    """IoU of two polygons, rasterised on a grid ``supersample`` times finer than pixels,
    over their common bounding box only (the whole image would cost 100× more)."""
    both = np.vstack([a, b])
    lo = np.floor(both.min(axis=0)) - 2
    hi = np.ceil(both.max(axis=0)) + 2
    shape = (int(hi[1] - lo[1]), int(hi[0] - lo[0]))
    return float(iou(a - lo, b - lo, shape, supersample))


def segments(data: RunData) -> list[Segment]:
    """The phases one after the other, with their attempt numbers and exit reasons."""
    out: list[Segment] = []
    phases = data.phases
    for index, (start, name) in enumerate(phases):
        end, following = (phases[index + 1] if index + 1 < len(phases) else (None, None))
        attempt, reason = 1, ''
        for log_ns, _, message, values in data.supervisor:
            if log_ns < start:
                continue
            phase = values.get('phase')
            if phase == name and (end is None or log_ns < end):
                with contextlib.suppress(ValueError):
                    attempt = max(attempt, int(values.get('attempt', '1')))
            elif following is not None and phase == following and log_ns >= end:
                reason = values.get('reason', '') or message
                break
        out.append(Segment(name, start, end, following, attempt, reason))
    return out


def phase_table(parts: Sequence[Segment], end_ns: int | None = None) -> list[dict]:
    """Each task once, in the order first entered: ``{name, ok, seconds, attempts}``.

    ``ok`` when the run went on from its last stay to a phase other than failed or aborted;
    ``seconds`` sums every stay (a regrasp comes back to grasp); a stay the recording ends
    in counts up to ``end_ns``.
    """
    table: dict[str, dict] = {}
    for part in parts:
        if part.name in NOT_TASKS:
            continue
        end = part.end_ns if part.end_ns is not None else end_ns
        seconds = (end - part.start_ns) / 1e9 if end is not None else 0.0
        row = table.setdefault(part.name, {'name': part.name, 'ok': False, 'seconds': 0.0,
                                           'attempts': 1, 'entered': 0, 'reason': ''})
        row['seconds'] += max(seconds, 0.0)
        row['attempts'] = max(row['attempts'], part.attempt)
        row['entered'] += 1
        row['ok'] = part.next is not None and part.next not in ('failed', 'aborted')
        row['reason'] = part.reason
    for row in table.values():
        row['seconds'] = round(row['seconds'], 3)
    return list(table.values())


def evaluation_start(data: RunData) -> int | None:
    """Log time at which the first task began (None: the supervisor never started)."""
    for log_ns, name in data.phases:
        if name not in ('idle',):
            return log_ns
    return None


def signed_boundary(snake: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """(mean distance, mean signed distance) of the snake's points to the true outline;
    signed: positive outside the truth, so a snake that sits too wide shows > 0."""
    distances = boundary_distances(snake, truth)
    inside = points_in_polygon(snake, truth)
    return float(distances.mean()), float(np.where(inside, -distances, distances).mean())


def tracking_series(data: RunData, since_ns: int | None = None
                    ) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, int, np.ndarray]]:
    """Per object, per frame with both a snake and the truth: (stamps, IoUs, boundary
    errors in px, frames since ``since_ns`` with truth but no snake, signed errors)."""
    series = {}
    for name, snakes in data.snakes.items():
        truth = data.truth.get(name)
        if truth is None:
            continue
        stamps, ious, errors, signed, missing = [], [], [], [], 0
        for stamp in sorted(truth.by_stamp):
            if since_ns is not None and stamp < since_ns:
                continue
            snake = snakes.by_stamp.get(stamp, (0, np.empty((0, 2))))[1]
            true = truth.by_stamp[stamp][1]
            if len(snake) < 3 or len(true) < 3:
                missing += 1
                continue
            stamps.append(stamp)
            ious.append(polygon_iou(snake, true))
            error, outward = signed_boundary(snake, true)
            errors.append(error)
            signed.append(outward)
        series[name] = (np.array(stamps, dtype=np.int64), np.array(ious), np.array(errors),
                        missing, np.array(signed))
    return series


def tracking(series: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, int, np.ndarray]]
             ) -> dict[str, dict]:
    """Per object: mean IoU and boundary error (see :func:`tracking_series`)."""
    result: dict[str, dict] = {}
    for name, (_, ious, errors, missing, signed) in series.items():
        if not len(ious):
            result[name] = {'iou_mean': None, 'boundary_px_mean': None, 'frames': 0,
                            'frames_without_snake': missing}
            continue
        result[name] = {
            'iou_mean': round(float(np.mean(ious)), 4),
            'iou_min': round(float(np.min(ious)), 4),
            'boundary_px_mean': round(float(np.mean(errors)), 3),
            'boundary_px_p95': round(float(np.percentile(errors, 95)), 3),
            'boundary_px_outward_mean': round(float(np.mean(signed)), 3),
            'frames': len(ious),
            'frames_without_snake': missing,
        }
    return result


def camera_frames(data: RunData) -> np.ndarray:
    """Stamps of every camera frame the bag knows of (ground truth or image)."""
    stamps: set[int] = set(data.image_stamps)
    for track in data.truth.values():
        stamps.update(track.by_stamp)
    return np.array(sorted(stamps), dtype=np.int64)


def processed_frames(data: RunData) -> np.ndarray:
    """Stamps of the frames the tracker processed (status, snakes or contacts of them)."""
    stamps: set[int] = set(data.tracker_levels)
    for track in data.snakes.values():
        stamps.update(track.by_stamp)
    stamps.update(data.contacts.stamp_ns)
    return np.array(sorted(stamps), dtype=np.int64)


def true_distances(data: RunData, a: str, b: str) -> dict[int, float]:
    """Distance between the true outlines of ``a`` and ``b``, per frame stamp."""
    ta, tb = data.truth.get(a), data.truth.get(b)
    if ta is None or tb is None:
        return {}
    return {s: outline_distance(ta.by_stamp[s][1], tb.by_stamp[s][1])
            for s in sorted(set(ta.by_stamp) & set(tb.by_stamp))}


def _onsets(touching: np.ndarray) -> list[int]:
    """Indices where ``touching`` turns true (not counting a start already touching)."""
    rising = np.flatnonzero(touching[1:] & ~touching[:-1]) + 1
    return [int(i) for i in rising]


def contact_delays(data: RunData, threshold: float = CONTACT_THRESHOLD_PX,
                   window: int = 30) -> tuple[dict[str, int | None], dict[str, list[dict]]]:
    """Per pair that truly touches: the detection delay in frames (the largest over every
    time it comes to touch; None when never detected), and each onset in detail.

    A detection counts for a true onset when it starts within ``window`` frames of it.
    """
    frames = camera_frames(data)
    index = {int(s): i for i, s in enumerate(frames)}
    detected: dict[str, dict[int, float]] = {}
    for stamp, values in zip(data.contacts.stamp_ns, data.contacts.values, strict=True):
        for pair, distance in values.items():
            detected.setdefault(pair, {})[stamp] = distance
    delays: dict[str, int | None] = {}
    details: dict[str, list[dict]] = {}
    for pair, measured in detected.items():
        a, _, b = pair.partition('|')
        truth = true_distances(data, a, b)
        if not truth:
            continue
        true_stamps = np.array(sorted(truth), dtype=np.int64)
        true_touch = np.array([truth[s] < threshold for s in true_stamps])
        seen = np.array(sorted(measured), dtype=np.int64)
        seen_touch = np.array([measured[s] < threshold for s in seen])
        true_onsets = [int(true_stamps[i]) for i in _onsets(true_touch)]
        seen_onsets = [int(seen[i]) for i in _onsets(seen_touch)]
        if not true_onsets:
            continue
        rows = []
        for onset in true_onsets:
            k = index.get(onset, int(np.searchsorted(frames, onset)))
            candidates = [index.get(s, int(np.searchsorted(frames, s))) for s in seen_onsets]
            near = [j for j in candidates if abs(j - k) <= window]
            delay = min(near, key=lambda j: abs(j - k)) - k if near else None
            at_detection = None
            if delay is not None and 0 <= k + delay < len(frames):
                at_detection = truth.get(int(frames[k + delay]))
            rows.append({'true_stamp_ns': onset, 'frame': k, 'delay_frames': delay,
                         'true_distance_px': round(truth[onset], 3),
                         'true_distance_at_detection_px':
                             None if at_detection is None else round(at_detection, 3)})
        details[pair] = rows
        known = [r['delay_frames'] for r in rows if r['delay_frames'] is not None]
        delays[pair] = (max(known, key=abs) if len(known) == len(rows) else None)
    return delays, details


def frame_rate(data: RunData) -> dict:
    """Processed frames per second, camera rate, and frames the loop never processed."""
    camera = camera_frames(data)
    processed = processed_frames(data)
    result = {'fps': None, 'camera_fps': None, 'dropped_frames': None,
              'frames_processed': len(processed), 'camera_frames': len(camera)}
    if len(camera) >= 2:
        result['camera_fps'] = round((len(camera) - 1) / ((camera[-1] - camera[0]) / 1e9), 2)
        gaps = np.diff(camera) / 1e9
        result['camera_max_gap_ms'] = round(float(gaps.max()) * 1000, 1)
    if len(processed) >= 2:
        span = (processed[-1] - processed[0]) / 1e9
        result['fps'] = round((len(processed) - 1) / span, 2) if span > 0 else None
        inside = camera[(camera >= processed[0]) & (camera <= processed[-1])]
        result['dropped_frames'] = int(np.count_nonzero(~np.isin(inside, processed)))
    return result


def _stats_ms(samples: Iterable[float]) -> dict:
    values = np.array(list(samples), dtype=float)
    if values.size == 0:
        return {'median': None, 'p95': None, 'samples': 0}
    return {'median': round(float(np.median(values)), 2),
            'p95': round(float(np.percentile(values, 95)), 2),
            'samples': int(values.size)}


def latency_samples(data: RunData) -> dict[str, list[float]]:
    """Milliseconds from frame stamp to receipt, per stage of the loop."""
    frames = set(camera_frames(data).tolist())

    def first_per_stamp(log_ns: Sequence[int], stamps: Sequence[int]) -> list[float]:
        first: dict[int, int] = {}
        for log, stamp in zip(log_ns, stamps, strict=True):
            if stamp and (not frames or stamp in frames) and stamp not in first:
                first[stamp] = log
        return [(log - stamp) / 1e6 for stamp, log in first.items()]

    truth_log = [(log, stamp) for track in data.truth.values()
                 for stamp, (log, _) in track.by_stamp.items()]
    snake_log = [(log, stamp) for track in data.snakes.values()
                 for stamp, (log, _) in track.by_stamp.items()]
    probe = data.probe.get('/fma/command', [])
    probed = first_per_stamp([r for _, r in probe], [s for s, _ in probe])
    probe_contacts = data.probe.get('/contacts', [])
    recorded = first_per_stamp(data.commands.log_ns, data.commands.stamp_ns)
    return {
        'command': probed or recorded,
        'command_recorder': recorded,
        'contacts_probe': first_per_stamp([r for _, r in probe_contacts],
                                          [s for s, _ in probe_contacts]),
        'contacts': first_per_stamp(data.contacts.log_ns, data.contacts.stamp_ns),
        'snakes': first_per_stamp([lg for lg, _ in snake_log], [s for _, s in snake_log]),
        'recorder': first_per_stamp([lg for lg, _ in truth_log], [s for _, s in truth_log]),
    }


def compute(data: RunData, threshold: float = CONTACT_THRESHOLD_PX) -> tuple[dict, dict]:
    """``(figures, details)``: the figures of figures.json, and what the report adds."""
    parts = segments(data)
    end = max([*data.states.log_ns, *(t for t, _ in data.phases)], default=None)
    phases = phase_table(parts, end)
    final = data.phases[-1][1] if data.phases else None
    since = evaluation_start(data)
    series = tracking_series(data, since)
    tracked = tracking(series)
    delays, onsets = contact_delays(data, threshold)
    rate = frame_rate(data)
    samples = latency_samples(data)
    figures = {
        'scenario': data.scenario,
        'success': final == 'done',
        'final_phase': final,
        'phases': [{k: row[k] for k in ('name', 'ok', 'seconds', 'attempts')}
                   for row in phases],
        'tracking': {name: {'iou_mean': t['iou_mean'], 'boundary_px_mean': t['boundary_px_mean']}
                     for name, t in tracked.items()},
        'contact_delay_frames': delays,
        'fps': rate['fps'],
        'dropped_frames': rate['dropped_frames'],
        'latency_ms': {k: v for k, v in _stats_ms(samples['command']).items() if k != 'samples'},
    }
    details = {
        'segments': parts,
        'phases': phases,
        'tracking': tracked,
        'tracking_series': series,
        'contact_onsets': onsets,
        'rate': rate,
        'latency': {stage: _stats_ms(values) for stage, values in samples.items()},
        'latency_samples': samples,
        'latency_source': 'probe' if data.probe.get('/fma/command') else 'recorder',
        'evaluation_start_ns': since,
        'threshold_px': threshold,
    }
    return figures, details


def combine(runs: Sequence[tuple[str, dict, dict]]) -> dict:
    """The figures of several scenarios together (``(name, figures, details)`` each).

    Tracking is averaged over every evaluated frame of an object, latency pooled over every
    command, the frame rate is the lowest, dropped frames are summed and a pair's delay is
    its worst; ``scenarios`` keeps each scenario's own figures.
    """
    tracking_sum: dict[str, list[float]] = {}
    delays: dict[str, int | None] = {}
    latencies: list[float] = []
    phases, rates, dropped = [], [], 0
    for name, figures, details in runs:
        phases += [{**row, 'scenario': name} for row in figures['phases']]
        for obj, t in details['tracking'].items():
            if t['frames']:
                acc = tracking_sum.setdefault(obj, [0.0, 0.0, 0])
                acc[0] += t['iou_mean'] * t['frames']
                acc[1] += t['boundary_px_mean'] * t['frames']
                acc[2] += t['frames']
        for pair, delay in figures['contact_delay_frames'].items():
            if pair in delays and (delays[pair] is None or delay is None):
                delays[pair] = None
            elif delay is not None:
                delays[pair] = max(delays.get(pair, delay), delay, key=abs)
            else:
                delays[pair] = None
        latencies += details['latency_samples']['command']
        if figures['fps'] is not None:
            rates.append(figures['fps'])
        dropped += figures['dropped_frames'] or 0
    stats = _stats_ms(latencies)
    return {
        'success': bool(runs) and all(f['success'] for _, f, _ in runs),
        'phases': phases,
        'tracking': {obj: {'iou_mean': round(i / n, 4), 'boundary_px_mean': round(b / n, 3)}
                     for obj, (i, b, n) in tracking_sum.items()},
        'contact_delay_frames': delays,
        'fps': min(rates) if rates else None,
        'dropped_frames': dropped,
        'latency_ms': {'median': stats['median'], 'p95': stats['p95']},
        'scenarios': {name: figures for name, figures, _ in runs},
    }
