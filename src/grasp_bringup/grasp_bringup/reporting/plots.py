"""The report's pictures: PNG plots (matplotlib, no display) and annotated frames (OpenCV).

Times on every plot are seconds from the first message of the run; the phases of the
supervisor are shaded behind the curves in the same colours as on the timeline.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from grasp_bringup.reporting.bag_data import RunData
from grasp_bringup.reporting.figures import Segment, true_distances
from grasp_vision_snakes.algorithm.track_status import TrackLevel
from grasp_vision_snakes.algorithm.tracker import ObjectResult
from grasp_vision_snakes.debug_image import draw_snakes

PHASE_COLOURS = {
    'idle': '#d9d9d9', 'calibrate': '#9ecae1', 'touch': '#a1d99b', 'grasp': '#fdd0a2',
    'extract': '#bcbddc', 'done': '#74c476', 'failed': '#fb6a4a', 'aborted': '#fdae6b',
}
TRUTH_COLOUR_RGB = (255, 64, 255)


def _pyplot():
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def _seconds(times_ns: Sequence[int] | np.ndarray, origin_ns: int) -> np.ndarray:
    return (np.asarray(times_ns, dtype=np.int64) - origin_ns) / 1e9


def _shade(ax, parts: Sequence[Segment], origin: int, end: int, labels: bool) -> None:
    for part in parts:
        stop = part.end_ns if part.end_ns is not None else end
        ax.axvspan((part.start_ns - origin) / 1e9, (stop - origin) / 1e9,
                   color=PHASE_COLOURS.get(part.name, '#eeeeee'), alpha=0.35, lw=0,
                   label=None)
        if labels and stop > part.start_ns:
            ax.text(((part.start_ns + stop) / 2 - origin) / 1e9, 1.0, part.name,
                    transform=ax.get_xaxis_transform(), ha='center', va='bottom', fontsize=7)


def timeline(parts: Sequence[Segment], origin: int, end: int, path: Path,
             title: str = '') -> Path:
    """One bar per stay in a phase, attempts written on it."""
    plt = _pyplot()
    names = [p.name for p in parts]
    rows = list(dict.fromkeys(names))
    fig, ax = plt.subplots(figsize=(9, 0.5 + 0.45 * max(len(rows), 1)))
    for part in parts:
        stop = part.end_ns if part.end_ns is not None else end
        start_s, width = (part.start_ns - origin) / 1e9, max((stop - part.start_ns) / 1e9, 0.05)
        y = rows.index(part.name)
        ax.barh(y, width, left=start_s, color=PHASE_COLOURS.get(part.name, '#cccccc'),
                edgecolor='black', linewidth=0.5)
        if part.attempt > 1 or names.count(part.name) > 1:
            ax.text(start_s + width / 2, y, f'#{part.attempt}', ha='center', va='center',
                    fontsize=7)
    ax.set_yticks(range(len(rows)), rows)
    ax.invert_yaxis()
    ax.set_xlabel('time (s)')
    ax.set_title(title or 'supervisor phases')
    ax.grid(axis='x', alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def distances_and_pressures(data: RunData, parts: Sequence[Segment], origin: int, end: int,
                            path: Path, threshold: float, title: str = '') -> Path:
    """Snake distance per pair (and the true one), chamber pressures, arm height."""
    plt = _pyplot()
    has_z = bool(data.z_commands)
    fig, axes = plt.subplots(3 if has_z else 2, 1, figsize=(11, 7.5 if has_z else 6),
                             sharex=True)
    ax = axes[0]
    pairs = data.contacts.names()
    colours = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for index, pair in enumerate(pairs):
        colour = colours[index % len(colours)]
        rows = [(t, v[pair]) for t, v in zip(data.contacts.stamp_ns, data.contacts.values,
                                             strict=True) if pair in v]
        if rows:
            t, d = zip(*rows, strict=True)
            ax.plot(_seconds(t, origin), d, color=colour, lw=1.2, label=f'{pair} (snakes)')
        a, _, b = pair.partition('|')
        truth = true_distances(data, a, b)
        if truth:
            ax.plot(_seconds(list(truth), origin), list(truth.values()), color=colour, lw=0.8,
                    ls='--', label=f'{pair} (truth)')
    ax.axhline(threshold, color='black', lw=0.6, ls=':', label=f'contact {threshold:g} px')
    ax.set_ylabel('distance (px)')
    ax.set_yscale('symlog', linthresh=2.0)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7, loc='upper left', bbox_to_anchor=(1.01, 1.0))
    _shade(ax, parts, origin, end, labels=True)
    ax.set_title(title or 'distances and pressures', pad=14)

    ax = axes[1]
    every = data.states.values + data.commands.values
    chambers = [c for c in data.states.names() if any(abs(v.get(c, 0.0)) > 100.0 for v in every)]
    for index, chamber in enumerate(chambers):
        colour = colours[index % len(colours)]
        rows = [(t, v[chamber] / 1000) for t, v in zip(data.states.log_ns, data.states.values,
                                                       strict=True) if chamber in v]
        if rows:
            t, p = zip(*rows, strict=True)
            ax.plot(_seconds(t, origin), p, color=colour, lw=1.2, label=f'{chamber} measured')
        rows = [(t, v[chamber] / 1000) for t, v in zip(data.commands.log_ns,
                                                       data.commands.values, strict=True)
                if chamber in v]
        if rows:
            t, p = zip(*rows, strict=True)
            ax.step(_seconds(t, origin), p, where='post', color=colour, lw=0.7, ls='--',
                    label=f'{chamber} set-point')
    ax.set_ylabel('pressure (kPa)')
    if chambers:
        ax.legend(fontsize=7, loc='upper left', bbox_to_anchor=(1.01, 1.0))
    _shade(ax, parts, origin, end, labels=False)
    if has_z:
        ax = axes[2]
        t, z = zip(*data.z_commands, strict=True)
        ax.step(_seconds(t, origin), np.array(z) * 1000, where='post', color='black', lw=1.0)
        ax.set_ylabel('arm z command (mm)')
        _shade(ax, parts, origin, end, labels=False)
    axes[-1].set_xlabel('time (s)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def tracking_over_time(series: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
                       parts: Sequence[Segment], origin: int, end: int, path: Path,
                       title: str = '') -> Path:
    """IoU and boundary error per object per frame (``series``: stamps, ious, errors)."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    for name, (stamps, ious, errors) in series.items():
        axes[0].plot(_seconds(stamps, origin), ious, lw=1.0, label=name)
        axes[1].plot(_seconds(stamps, origin), errors, lw=1.0, label=name)
    axes[0].set_ylabel('IoU with truth')
    axes[0].axhline(0.9, color='black', lw=0.6, ls=':')
    axes[1].set_ylabel('boundary error (px)')
    axes[1].axhline(1.0, color='black', lw=0.6, ls=':')
    axes[1].set_xlabel('time (s)')
    axes[0].legend(fontsize=7)
    for ax in axes:
        _shade(ax, parts, origin, end, labels=ax is axes[0])
    axes[0].set_title(title or 'tracking against ground truth', pad=14)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def debug_frame(rgb: np.ndarray, snakes: dict[str, np.ndarray | None],
                levels: dict[str, int], truth: dict[str, np.ndarray] | None = None,
                caption: str = '') -> np.ndarray:
    """The tracker's debug picture (its own drawing), with the ground truth and a caption."""
    canvas = rgb.copy()
    for polygon in (truth or {}).values():
        points = np.round(np.asarray(polygon) * 16).astype(np.int32)
        cv2.polylines(canvas, [points], True, TRUTH_COLOUR_RGB, 1, cv2.LINE_AA, shift=4)
    results = [ObjectResult(name, None if polygon is None else np.asarray(polygon),
                            TrackLevel(min(max(levels.get(name, 0), 0), 2)), '')
               for name, polygon in snakes.items()]
    canvas = draw_snakes(canvas, results)
    if caption:
        cv2.rectangle(canvas, (0, canvas.shape[0] - 20), (canvas.shape[1], canvas.shape[0]),
                      (0, 0, 0), -1)
        cv2.putText(canvas, caption, (6, canvas.shape[0] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (255, 255, 255), 1, cv2.LINE_AA)
    return canvas


def save_rgb(path: Path, rgb: np.ndarray) -> Path:
    if not cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise OSError(f'{path}: cannot write the image')
    return path


def contact_sheet(images: Sequence[np.ndarray], columns: int = 3,
                  width: int = 320) -> np.ndarray | None:
    """Several frames side by side, each scaled to ``width`` pixels."""
    if not images:
        return None
    scaled = [cv2.resize(i, (width, round(i.shape[0] * width / i.shape[1])),
                         interpolation=cv2.INTER_AREA) for i in images]
    height = max(s.shape[0] for s in scaled)
    blank = np.zeros((height, width, 3), np.uint8)
    rows = []
    for start in range(0, len(scaled), columns):
        row = scaled[start:start + columns]
        row = [np.pad(s, ((0, height - s.shape[0]), (0, 0), (0, 0))) for s in row]
        row += [blank] * (columns - len(row)) if len(scaled) > columns else []
        rows.append(np.hstack(row))
    return np.vstack(rows)
