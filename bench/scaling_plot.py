"""bench/out/scaling.png: the tracker's time per frame against points and against image area.

From bench/out/tracker_speed.json. Drawn with matplotlib when it is installed (Agg, no
display), otherwise with OpenCV (always there: the tracker needs it).
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np

SIZE_LABELS = {320: '320x240', 640: '640x480', 1280: '1280x960'}


def _series(rows: list[dict]):
    """(left, right): median ms vs points per (snakes, size); vs area per (snakes, points)."""
    by_points: dict[tuple[int, int], list[tuple[float, float]]] = {}
    by_area: dict[tuple[int, int], list[tuple[float, float]]] = {}
    for r in rows:
        by_points.setdefault((r['snakes'], r['width']), []).append((r['points'],
                                                                    r['median_ms']))
        area = r['width'] * r['height'] / 1e6
        by_area.setdefault((r['snakes'], r['points']), []).append((area, r['median_ms']))
    keep = {k: sorted(v) for k, v in by_points.items() if len(v) >= 2}
    keep_area = {k: sorted(v) for k, v in by_area.items() if len(v) >= 2}
    return keep, keep_area


def draw_scaling(source: Path, target: Path) -> Path:
    rows = json.loads(Path(source).read_text())['rows']
    by_points, by_area = _series(rows)
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        import matplotlib
    except ImportError:
        _draw_with_opencv(by_points, by_area, target)
        return target
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 5.5))
    for (snakes, width), values in sorted(by_points.items()):
        x, y = np.array(values).T
        left.plot(x, y, marker='o', label=f'{snakes} snake(s), {SIZE_LABELS[width]}')
    left.set(xlabel='points per snake', ylabel='median ms per frame', xscale='log',
             yscale='log', title='time vs points (a point every 6 px)')
    left.set_xticks([20, 40, 80, 160], labels=['20', '40', '80', '160'])
    left.xaxis.set_minor_formatter(NullFormatter())
    left.grid(True, which='both', alpha=0.3)
    left.legend(fontsize=7, ncol=3, loc='upper center', bbox_to_anchor=(0.5, -0.15))
    for (snakes, points), values in sorted(by_area.items()):
        x, y = np.array(values).T
        right.plot(x, y, marker='o', label=f'{snakes} x {points} points')
    right.set(xlabel='image area (megapixels)', ylabel='median ms per frame', xscale='log',
              yscale='log', title='time vs image area')
    right.set_xticks([0.0768, 0.3072, 1.2288], labels=['320x240', '640x480', '1280x960'])
    right.xaxis.set_minor_formatter(NullFormatter())
    right.grid(True, which='both', alpha=0.3)
    right.legend(fontsize=7, ncol=3, loc='upper center', bbox_to_anchor=(0.5, -0.15))
    figure.suptitle('snake tracker, one core (bench/tracker_speed.py)')
    figure.tight_layout()
    figure.savefig(target, dpi=110)
    plt.close(figure)
    return target


def _draw_with_opencv(by_points: dict, by_area: dict, target: Path) -> None:
    """The same two panels, log-log, with cv2 lines and text."""
    import cv2

    width, height, margin = 560, 420, 60
    canvas = np.full((height, 2 * width, 3), 255, np.uint8)
    colours = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
               (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
               (0, 0, 0), (90, 90, 200)]
    all_ms = [ms for series in (by_points, by_area) for v in series.values() for _, ms in v]
    y_lo, y_hi = np.log10(max(min(all_ms), 1e-3)) - 0.1, np.log10(max(all_ms)) + 0.1
    panels = ((0, by_points, (20, 160), 'points per snake', lambda k: f'{k[0]} x {k[1]}px'),
              (width, by_area, (0.0768, 1.2288), 'image area (Mpx)',
               lambda k: f'{k[0]} x {k[1]} pts'))
    for x_offset, series, (x_lo, x_hi), label, name in panels:
        lx_lo, lx_hi = np.log10(x_lo) - 0.05, np.log10(x_hi) + 0.05

        def to_pixel(x, y, lx_lo=lx_lo, lx_hi=lx_hi, x_offset=x_offset):
            px = x_offset + margin + (np.log10(x) - lx_lo) / (lx_hi - lx_lo) * (width - 2 * margin)
            py = height - margin - (np.log10(y) - y_lo) / (y_hi - y_lo) * (height - 2 * margin)
            return int(px), int(py)

        cv2.rectangle(canvas, (x_offset + margin, margin),
                      (x_offset + width - margin, height - margin), (0, 0, 0), 1)
        for tick in (0.5, 1, 2, 5, 10, 20, 50, 100):
            if y_lo <= np.log10(tick) <= y_hi:
                _, py = to_pixel(x_lo, tick)
                cv2.putText(canvas, f'{tick:g}', (x_offset + 15, py + 4),
                            cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        ticks = (20, 40, 80, 160) if x_offset == 0 else (0.0768, 0.3072, 1.2288)
        for tick in ticks:
            px, _ = to_pixel(tick, 10 ** y_lo)
            text = f'{tick:g}' if x_offset == 0 else SIZE_LABELS[{0.0768: 320, 0.3072: 640,
                                                                  1.2288: 1280}[tick]]
            cv2.putText(canvas, text, (px - 15, height - margin + 18),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        cv2.putText(canvas, label, (x_offset + width // 2 - 60, height - 20),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        cv2.putText(canvas, 'median ms per frame (log-log)', (x_offset + margin, margin - 15),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        for index, (key, values) in enumerate(sorted(series.items())):
            colour = colours[index % len(colours)][::-1]
            points = [to_pixel(x, y) for x, y in values]
            for a, b in itertools.pairwise(points):
                cv2.line(canvas, a, b, colour, 2, cv2.LINE_AA)
            for point in points:
                cv2.circle(canvas, point, 3, colour, -1, cv2.LINE_AA)
            cv2.putText(canvas, name(key), (x_offset + margin + 5, margin + 15 + 14 * index),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1, cv2.LINE_AA)
    cv2.imwrite(str(target), canvas)
