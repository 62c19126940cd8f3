"""The paper's greedy snake done the plain way: a Python loop, one point at a time.

The reference the vectorised tracker (``grasp_vision_snakes.algorithm.greedy``) is measured
against in ``bench/compare_peers.py``. It computes the same energy with the same definitions and the
same normalisation (docs/snake_algorithm.md): for each control point in turn, for each of its
``window`` × ``window`` positions,

    E = α·E_cont + β_i·E_curv + γ·E_image + δ·E_balloon

with E_cont and E_curv (equations 3–5) normalised to [0, 1] over the window, E_image from
the colour-aware Sobel magnitude normalised to [−1, 0], and the ±1 colour balloon, the floors
on each window's spread, corner relaxation (β_i = 0 at sharp corners on strong edges) and the
``min_energy_gain`` rule of ``GreedyParameters``. The image features (edge strength and the
share of object-coloured pixels around each pixel) come from the same OpenCV code as the
tracker's (``features.compute_feature_maps``, in a region around the snake): the comparison
is of the greedy iteration, not of the filters.

The same validity rules as the tracker's validation pass (``greedy.keep_valid_moves``): a
move is refused when it brings the point closer than ``min_spacing`` to a neighbour, makes the
contour fold back by more than ``max_turn_degrees`` at itself or a neighbour (where it did not
already), makes one of its two segments cross another segment of the snake, or flips the
snake's winding; the point then takes its next best candidate that is valid. After each
frame's fit, the tracker's own clean-up: ``geometry.remove_folds`` and ``geometry.resample``
(numpy, once a frame; the iteration is what is compared). Without those a snake chasing an
object 8 px a frame crowds its trailing points, curls at a corner and the curl, balloon
reversed, grows without bound.

Differences from the vectorised tracker, which are what Williams & Shah did:

- SEQUENTIAL update: each point moves at once, and the next point's energy sees it
  (the tracker evaluates every point against the snake of the previous iteration and
  repairs clashes afterwards). d̄, the mean spacing, and the corner flags are computed once
  at the start of an iteration.
- The local tests (spacing, folds) run on every candidate in order of energy, the global
  ones (crossing, O(N); winding) only on the candidate that passed them.
- No motion prediction and no loss detection.

Pure Python scalar arithmetic (``math``, lists): no numpy in the inner loops, which is the
fastest a plain loop gets in CPython (numpy scalars are slower than floats).
"""

from __future__ import annotations

import math

import numpy as np

from grasp_common.polygons import object_on_left
from grasp_vision_snakes.algorithm.colour_model import HsvRange
from grasp_vision_snakes.algorithm.energies import window_offsets
from grasp_vision_snakes.algorithm.features import Region, compute_feature_maps
from grasp_vision_snakes.algorithm.geometry import remove_folds, resample
from grasp_vision_snakes.algorithm.greedy import GreedyParameters


def _turn_cos(ax: float, ay: float, bx: float, by: float) -> float:
    """cos of the turn from direction a to direction b; −1 when one of them is zero."""
    norm = math.hypot(ax, ay) * math.hypot(bx, by)
    return (ax * bx + ay * by) / norm if norm > 0 else -1.0


class PlainGreedySnake:
    """One snake tracked frame to frame by the plain sequential greedy loop."""

    def __init__(
        self,
        polygon: np.ndarray,
        colour: HsvRange,
        params: GreedyParameters | None = None,
        search_margin_px: int = 24,
        edge_blur_sigma: float = 1.0,
        mask_closing_px: int = 2,
        resample_px: tuple[float, float] | None = (3.0, 12.0),
    ):
        self.points = [list(map(float, p)) for p in object_on_left(np.asarray(polygon, float))]
        self.colour = colour
        self.params = params or GreedyParameters()
        self.margin = search_margin_px
        self.blur = edge_blur_sigma
        self.closing = mask_closing_px
        self.resample_px = resample_px  # (min, max) segment length, None: keep the points
        self.offsets = [(float(x), float(y)) for x, y in window_offsets(self.params.window)]
        self.iterations = 0  # of the last frame's fit
        self.moving_iterations = 0  # of them, those in which a point still moved

    @property
    def polygon(self) -> np.ndarray:
        return np.array(self.points, dtype=np.float64)

    def process(self, rgb: np.ndarray) -> np.ndarray:
        """Fit the snake to ``rgb`` ((H, W, 3) uint8), starting where the last frame left it."""
        height, width = rgb.shape[:2]
        region, edge, fraction = self._features(rgb)
        self.iterations, self.moving_iterations = self._fit(edge, fraction, region, width,
                                                            height)
        snake = remove_folds(self.polygon, self.params.max_turn_degrees)
        if self.resample_px is not None:
            snake = resample(snake, *self.resample_px)
        self.points = [list(map(float, q)) for q in snake]
        return self.polygon

    def _features(self, rgb: np.ndarray) -> tuple[Region, list, list]:
        """Edge strength and object fraction around the snake, as nested lists [row][col]."""
        region = Region.around(self.polygon, self.margin, rgb.shape)
        maps = compute_feature_maps(rgb, [region], [self.colour], self.params.window,
                                    self.blur, self.closing)
        rows, cols = region.height, region.width
        return (region, maps.edge.reshape(rows, cols).tolist(),
                maps.fraction.reshape(rows, cols).tolist())

    def energies_now(self, rgb: np.ndarray) -> np.ndarray:
        """(P, K) energy of every window position of every point, nothing moved.

        With nothing moved yet the sequential and the simultaneous update see the same
        snake, so this must equal ``greedy.greedy_step(...).energies``: the check that both
        implement one energy (``compare_peers.py`` runs it).
        """
        height, width = rgb.shape[:2]
        region, edge, fraction = self._features(rgb)
        lookup = _lookup_in(region)
        pts, n = self.points, len(self.points)
        mean_spacing = sum(
            math.hypot(pts[(i + 1) % n][0] - pts[i][0], pts[(i + 1) % n][1] - pts[i][1])
            for i in range(n)
        ) / n
        betas = self._betas(pts, edge, lookup)
        return np.array([
            self.window_energies(pts[i][0], pts[i][1], pts[i - 1], pts[(i + 1) % n],
                                 mean_spacing, betas[i], edge, fraction, lookup, width,
                                 height)[1]
            for i in range(n)
        ])

    def _fit(self, edge, fraction, region: Region, width: int, height: int) -> tuple[int, int]:
        """Iterate until no point moves (or only oscillates); (iterations, moving ones)."""
        p = self.params
        pts = self.points
        n = len(pts)
        lookup = _lookup_in(region)
        min_cos = math.cos(math.radians(p.max_turn_degrees))
        before_last: list[list[float]] | None = None
        for iteration in range(1, p.max_iterations + 1):
            start = [q[:] for q in pts]
            mean_spacing = sum(
                math.hypot(pts[(i + 1) % n][0] - pts[i][0], pts[(i + 1) % n][1] - pts[i][1])
                for i in range(n)
            ) / n
            betas = self._betas(pts, edge, lookup)
            self._area = _signed_area(pts)
            for i in range(n):
                prev, nxt = pts[i - 1], pts[(i + 1) % n]
                best = self._best_position(i, pts, prev, nxt, mean_spacing, betas[i], edge,
                                           fraction, lookup, width, height, min_cos)
                if best is not None:
                    pts[i] = best
            moved = [i for i in range(n) if pts[i] != start[i]]
            progressing = [i for i in moved if before_last is None or pts[i] != before_last[i]]
            before_last = start
            if not progressing:
                return iteration, iteration - 1
        return p.max_iterations, p.max_iterations

    def _betas(self, pts, edge, lookup) -> list[float]:
        """β per point: 0 at a corner (curvature a local maximum, sharp, on a strong edge)."""
        p = self.params
        n = len(pts)
        if not p.corner_relaxation:
            return [p.beta] * n
        curvature = []
        for i in range(n):
            prev, here, nxt = pts[i - 1], pts[i], pts[(i + 1) % n]
            curvature.append(_curvature(here[0] - prev[0], here[1] - prev[1],
                                        nxt[0] - here[0], nxt[1] - here[1]))
        betas = []
        for i in range(n):
            here = curvature[i]
            corner = (here >= curvature[i - 1] and here >= curvature[(i + 1) % n]
                      and here > p.corner_curvature
                      and lookup(edge, pts[i][0], pts[i][1]) > p.corner_edge)
            betas.append(0.0 if corner else p.beta)
        return betas

    def _best_position(self, i, pts, prev, nxt, mean_spacing, beta, edge, fraction, lookup,
                       width, height, min_cos):
        """Point i's valid window position of least energy, or None to stay."""
        p = self.params
        px, py = pts[i]
        n = len(pts)
        cands, totals = self.window_energies(px, py, prev, nxt, mean_spacing, beta, edge,
                                             fraction, lookup, width, height)
        stay = totals[0]  # offset (0, 0) comes first
        before, after = pts[i - 2], pts[(i + 2) % n]
        for k in sorted(range(1, len(cands)), key=totals.__getitem__):
            if totals[k] > stay - p.min_energy_gain:
                return None
            cx, cy = cands[k]
            if not self._valid(cx, cy, px, py, prev, nxt, before, after, min_cos):
                continue
            # Winding: the shoelace area changes by this when only point i moves.
            area = self._area + 0.5 * ((cx - px) * (nxt[1] - prev[1])
                                       - (cy - py) * (nxt[0] - prev[0]))
            if area * self._area <= 0 or _crosses(pts, i, cx, cy):
                continue
            self._area = area
            return [cx, cy]
        return None

    def window_energies(self, px, py, prev, nxt, mean_spacing, beta, edge, fraction, lookup,
                        width, height) -> tuple[list, list]:
        """Every window position of the point at (px, py) and its total energy E."""
        p = self.params
        # Region of the neighbourhood: INSIDE +1, EDGE 0, OUTSIDE −1 (balloon_threshold ε).
        share = lookup(fraction, px, py)
        region = 1 if share > p.balloon_threshold else (-1 if share < 1 - p.balloon_threshold
                                                        else 0)
        nx, ny = _inward_normal(px, py, prev, nxt)
        conts, curvs, grads, balloons, cands = [], [], [], [], []
        for ox, oy in self.offsets:
            cx = min(max(px + ox, 0.0), width - 1.0)
            cy = min(max(py + oy, 0.0), height - 1.0)
            bx, by = cx - prev[0], cy - prev[1]
            fx, fy = nxt[0] - cx, nxt[1] - cy
            back, forward = math.sqrt(bx * bx + by * by), math.sqrt(fx * fx + fy * fy)
            cont = max(abs(mean_spacing - back), abs(mean_spacing - forward))
            conts.append(cont if cont - 0.1 * mean_spacing > 0 else 0.0)
            curvs.append(_curvature(bx, by, fx, fy))
            grads.append(lookup(edge, cx, cy))
            side = nx * ox + ny * oy
            balloons.append(region * (1.0 if side > 0 else (-1.0 if side < 0 else 0.0)))
            cands.append((cx, cy))
        cont_lo, cont_spread = min(conts), max(max(conts) - min(conts), p.continuity_floor)
        curv_lo, curv_spread = min(curvs), max(max(curvs) - min(curvs), p.curvature_floor)
        grad_lo, grad_spread = min(grads), max(max(grads) - min(grads), p.image_floor)
        totals = [
            p.alpha * (conts[k] - cont_lo) / cont_spread
            + beta * (curvs[k] - curv_lo) / curv_spread
            + p.gamma * (grad_lo - grads[k]) / grad_spread
            + p.delta * balloons[k]
            for k in range(len(cands))
        ]
        return cands, totals

    def _valid(self, cx, cy, px, py, prev, nxt, before, after, min_cos) -> bool:
        """No neighbour closer than min_spacing; no new fold at prev, here or next."""
        spacing = self.params.min_spacing
        if math.hypot(cx - prev[0], cy - prev[1]) < spacing:
            return False
        if math.hypot(nxt[0] - cx, nxt[1] - cy) < spacing:
            return False
        new = (
            _turn_cos(prev[0] - before[0], prev[1] - before[1], cx - prev[0], cy - prev[1]),
            _turn_cos(cx - prev[0], cy - prev[1], nxt[0] - cx, nxt[1] - cy),
            _turn_cos(nxt[0] - cx, nxt[1] - cy, after[0] - nxt[0], after[1] - nxt[1]),
        )
        old = (
            _turn_cos(prev[0] - before[0], prev[1] - before[1], px - prev[0], py - prev[1]),
            _turn_cos(px - prev[0], py - prev[1], nxt[0] - px, nxt[1] - py),
            _turn_cos(nxt[0] - px, nxt[1] - py, after[0] - nxt[0], after[1] - nxt[1]),
        )
        return not any(now < min_cos <= was for now, was in zip(new, old, strict=True))


def _signed_area(pts) -> float:
    n = len(pts)
    return 0.5 * sum(pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1]
                     for i in range(n))


def _segments_cross(ax, ay, bx, by, cx, cy, dx, dy) -> bool:
    """Do segments a→b and c→d intersect (touching counts), as geometry.segments_intersect."""
    d1 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    d2 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    d3 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    d4 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    if d1 * d2 > 0 or d3 * d4 > 0:
        return False
    return (min(ax, bx) <= max(cx, dx) and min(cx, dx) <= max(ax, bx)
            and min(ay, by) <= max(cy, dy) and min(cy, dy) <= max(ay, by))


def _crosses(pts, i: int, cx: float, cy: float) -> bool:
    """Would point i at (cx, cy) make its segments cross a non-adjacent one of the snake?

    Its new segments prev → c and c → next replace segments i−1 and i; each is tested
    against every segment but itself and its two neighbours (as the tracker's pass does).
    """
    n = len(pts)
    prev, nxt = pts[i - 1], pts[(i + 1) % n]
    skip_back = {(i - 2) % n, (i - 1) % n, i}
    skip_forward = {(i - 1) % n, i, (i + 1) % n}
    for j in range(n):
        a, b = pts[j], pts[(j + 1) % n]
        if j not in skip_back and _segments_cross(prev[0], prev[1], cx, cy,
                                                   a[0], a[1], b[0], b[1]):
            return True
        if j not in skip_forward and _segments_cross(cx, cy, nxt[0], nxt[1],
                                                      a[0], a[1], b[0], b[1]):
            return True
    return False


def _lookup_in(region: Region):
    """Value of a [row][col] table of ``region`` at image pixel (x, y), clamped to it."""
    x0, y0, cols, rows = region.x0, region.y0, region.width, region.height

    def lookup(table, x: float, y: float) -> float:
        col = min(max(round(x) - x0, 0), cols - 1)
        row = min(max(round(y) - y0, 0), rows - 1)
        return table[row][col]

    return lookup


def _curvature(bx: float, by: float, fx: float, fy: float) -> float:
    """Equation 5: |v_i/|v_i| − v_{i+1}/|v_{i+1}||² = 2 − 2 cos(turn); 4 without direction."""
    lengths = math.sqrt(bx * bx + by * by) * math.sqrt(fx * fx + fy * fy)
    return 2.0 - 2.0 * (bx * fx + by * fy) / lengths if lengths > 0 else 4.0


def _inward_normal(px: float, py: float, prev, nxt) -> tuple[float, float]:
    """Bisector of ∠p_{i−1} p_i p_{i+1}, towards the object (on the left, y down).

    Not scaled to unit length: the balloon wants only the side of it a candidate is on
    (``energies.inward_directions_of``, the same numbers).
    """
    ax, ay = prev[0] - px, prev[1] - py
    bx, by = nxt[0] - px, nxt[1] - py
    la, lb = math.hypot(ax, ay), math.hypot(bx, by)
    sx = (ax / la if la else 0.0) + (bx / lb if lb else 0.0)
    sy = (ay / la if la else 0.0) + (by / lb if lb else 0.0)
    chord_x, chord_y = nxt[0] - prev[0], nxt[1] - prev[1]
    left_x, left_y = chord_y, -chord_x
    if math.hypot(sx, sy) < 1e-9:
        sx, sy = left_x, left_y
    if sx * left_x + sy * left_y < 0:
        sx, sy = -sx, -sy
    return sx, sy
