"""Smoothing: a route polyline turned into lines, tangent corner arcs and turns in place.

1. Simplify (``simplify_polyline``): Douglas-Peucker with a 3 cm tolerance; a chord replaces a run of
   vertices only if it stays in free space (known from the route's own clearance when the run projects
   monotonically onto the chord, else by an exact segment query), so the dense 2 cm chords of parabolic
   GVD edges collapse to a few lines.
2. Fillet (``fillet_route``, paper §6.2): every corner gets a circular arc tangent to both sides. Its
   radius is min_turn_radius (at least half the wheel base), or with max_lateral_accel set, r_min(v) =
   max(min_turn_radius, v²/a_lat) at the speed a first profile on the simplified polyline reaches
   there. Tangent lengths must fit in the adjacent segments: radii shrink (never below the minimum),
   corners with too short a segment between them are merged (outer lines extended to their
   intersection, or a vertex dropped) when the new lines are free, and a corner that still cannot be
   rounded, or whose arc would leave free space, becomes a stop-and-turn: brake to rest, turn in place.
3. ``build_geometry`` adds the turns in place at the start (when the mission's start heading differs
   from the first segment's) and at the goal (when a goal heading is given).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from create_vc.errors import PlanningError
from create_vc.geometry import (
    ArcSegment,
    LineSegment,
    Segment,
    TurnInPlace,
    end_heading,
    start_heading,
    wrap_angle,
)
from create_vc.mission import Robot
from create_vc.planner.field import ClearanceField, memo_of
from create_vc.planner.limits import GRID_STEP_M, fillet_min_radius, leg_grid
from create_vc.planner.profile import max_velocity_profile

FloatArray = NDArray[np.float64]

#: Douglas-Peucker tolerance for the route polyline (m).
SIMPLIFY_TOLERANCE_M = 0.03
#: Turning angles below this are treated as straight (rad).
_STRAIGHT_RAD = 1e-6

#: A chord or arc counts as free when its clearance stays above this (m): one profile grid step, so the
#: profile's interval bound (c_i + c_{i+1} − Δs)/2 stays positive along it. With 0.1 mm here, a chord
#: could squeeze past a corner at 4 mm that the profile then cannot drive at all (found by the random
#: start/goal property test: "the speed limit drops to 0"); the missions' routes are unchanged.
_MIN_FREE_M = GRID_STEP_M
#: Spacing of clearance probes along candidate chords and arcs (m).
_PROBE_STEP_M = 0.02


def _segment_points(a: FloatArray, b: FloatArray, step: float = _PROBE_STEP_M) -> FloatArray:
    n = max(1, math.ceil(float(np.hypot(*(b - a))) / step))
    f = np.linspace(0.0, 1.0, n + 1)[:, None]
    return a[None, :] + f * (b - a)[None, :]


def _sampled_floor(field_: ClearanceField, a: FloatArray, b: FloatArray) -> float:
    """A lower bound of the clearance on ab from samples: min (c_i + c_{i+1} − Δ)/2 (1-Lipschitz)."""
    pts = _segment_points(a, b)
    c = np.asarray(field_.clearance(pts), dtype=float)
    step = float(np.hypot(*(b - a))) / (len(pts) - 1)
    return float(np.min(0.5 * (c[:-1] + c[1:] - step)))


def _chord_clearance(field_: ClearanceField, a: FloatArray, b: FloatArray) -> float:
    """Minimum clearance along ab: exact via ``segment_clearance`` if the field has it, else a lower bound."""
    exact = getattr(field_, "segment_clearance", None)
    if exact is not None:
        return float(exact(a, b))
    return _sampled_floor(field_, a, b)


def _path_clearance(field_: ClearanceField, pts: FloatArray) -> float:
    """Minimum clearance (or a lower bound of it) along the polyline ``pts``."""
    if len(pts) < 2:
        return float(np.min(np.asarray(field_.clearance(pts), dtype=float)))
    return min(_chord_clearance(field_, pts[i], pts[i + 1]) for i in range(len(pts) - 1))


def dedupe_polyline(points: ArrayLike, eps: float = 1e-9) -> FloatArray:
    """The polyline without repeated consecutive vertices."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        return pts
    keep = np.concatenate(([True], np.hypot(*np.diff(pts, axis=0).T) > eps))
    out = pts[keep]
    if len(out) == 1 and len(pts) > 1:
        out = np.vstack((out, pts[-1:]))
    return out


def simplify_polyline(
    points: ArrayLike, field_: ClearanceField, tolerance_m: float = SIMPLIFY_TOLERANCE_M
) -> FloatArray:
    """Douglas-Peucker that accepts a chord only if it is within tolerance and stays in free space.

    A chord is known free without a query when the vertices it replaces project monotonically onto it:
    then every chord point is within d_max (the largest vertex offset) of the polyline, so its
    clearance is at least min_k (c_k + c_{k+1} − len_k)/2 − d_max (clearance is 1-Lipschitz).
    Otherwise the exact segment clearance decides.
    """
    pts = dedupe_polyline(points)
    if len(pts) <= 2:
        return pts
    # Memoized on the field: the planner simplifies each route again when it looks for shortcuts.
    memo = memo_of(field_)
    key = ("simplify_polyline", pts.tobytes(), float(tolerance_m))
    if memo is not None and key in memo:
        return np.array(memo[key])
    out = _simplify(pts, field_, tolerance_m)
    if memo is not None:
        memo[key] = out.copy()
    return out


def _simplify(pts: FloatArray, field_: ClearanceField, tolerance_m: float) -> FloatArray:
    n = len(pts)
    c = np.asarray(field_.clearance(pts), dtype=float)
    seg_len = np.hypot(*np.diff(pts, axis=0).T)
    seg_floor = 0.5 * (c[:-1] + c[1:] - seg_len)  # lower bound of the clearance on each polyline piece
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    xs, ys = pts[:, 0].copy(), pts[:, 1].copy()  # contiguous: the offsets below run 2x faster
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = pts[i], pts[j]
        ab = b - a
        norm = math.hypot(ab[0], ab[1])
        if norm < 1e-12:
            d = np.hypot(xs[i + 1 : j] - a[0], ys[i + 1 : j] - a[1])
        else:
            d = np.abs(ab[0] * (ys[i + 1 : j] - a[1]) - ab[1] * (xs[i + 1 : j] - a[0])) / norm
        at = int(np.argmax(d))
        k = i + 1 + at
        d_max = float(d[at])  # the maximum itself (argmax: its first index; a NaN is both)
        if d_max <= tolerance_m and norm > 1e-12:
            proj = (pts[i : j + 1] - a) @ ab / norm
            monotone = bool(np.all(np.diff(proj) >= 0.0))
            if monotone and float(np.min(seg_floor[i:j])) - d_max > _MIN_FREE_M:
                continue
            if _chord_clearance(field_, a, b) > _MIN_FREE_M:
                continue
        keep[k] = True
        stack.append((i, k))
        stack.append((k, j))
    return pts[keep]


def _units(prev: FloatArray, p: FloatArray, nxt: FloatArray) -> tuple[float, float, float, float]:
    """The unit directions (x1, y1, x2, y2) into and out of vertex ``p``, in Python floats (the same
    IEEE operations as v / hypot(v) on the numpy differences, without numpy's per-call cost)."""
    px, py = float(p[0]), float(p[1])
    dx1, dy1 = px - float(prev[0]), py - float(prev[1])
    dx2, dy2 = float(nxt[0]) - px, float(nxt[1]) - py
    h1, h2 = math.hypot(dx1, dy1), math.hypot(dx2, dy2)
    return dx1 / h1, dy1 / h1, dx2 / h2, dy2 / h2


def _turn(prev: FloatArray, p: FloatArray, nxt: FloatArray) -> tuple[float, float]:
    """(unsigned turning angle, sign: +1 left/CCW, −1 right) at vertex ``p``."""
    x1, y1, x2, y2 = _units(prev, p, nxt)
    cross = x1 * y2 - y1 * x2
    dot = x1 * x2 + y1 * y2
    return math.atan2(abs(cross), dot), (1.0 if cross >= 0.0 else -1.0)


def _line_intersection(
    p1: FloatArray, d1: FloatArray, p2: FloatArray, d2: FloatArray
) -> tuple[float, float] | None:
    """Parameters (α, β) with p1 + α d1 = p2 + β d2, or None for parallel lines."""
    den = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(den) < 1e-12:
        return None
    w = p2 - p1
    return (w[0] * d2[1] - w[1] * d2[0]) / den, (w[0] * d1[1] - w[1] * d1[0]) / den


@dataclass
class _Corners:
    """Working state of the filleting: vertices, desired radius and stop flag per vertex."""

    pts: list[FloatArray]
    radius: list[float]
    stop: list[bool]

    def tangent(self, k: int) -> float:
        if k == 0 or k == len(self.pts) - 1 or self.stop[k]:
            return 0.0
        theta, _ = _turn(self.pts[k - 1], self.pts[k], self.pts[k + 1])
        return self.radius[k] * math.tan(theta / 2.0)

    def seg_len(self, j: int) -> float:
        return float(math.hypot(*(self.pts[j + 1] - self.pts[j])))

    def angles(self) -> FloatArray:
        """Turning angle at every vertex (0 at both ends), vectorised."""
        p = np.asarray(self.pts)
        d = np.diff(p, axis=0)
        u = d / np.hypot(d[:, 0], d[:, 1])[:, None]
        cross = u[:-1, 0] * u[1:, 1] - u[:-1, 1] * u[1:, 0]
        dot = np.einsum("ij,ij->i", u[:-1], u[1:])
        return np.concatenate(([0.0], np.arctan2(np.abs(cross), dot), [0.0]))

    def tangents(self) -> FloatArray:
        """Tangent length R·tan(θ/2) at every vertex (0 at the ends and at stop-and-turn corners)."""
        t = np.asarray(self.radius) * np.tan(self.angles() / 2.0)
        t[np.asarray(self.stop)] = 0.0
        t[0] = t[-1] = 0.0
        return t

    def seg_lens(self) -> FloatArray:
        d = np.diff(np.asarray(self.pts), axis=0)
        return np.hypot(d[:, 0], d[:, 1])

    def drop_straight(self) -> None:
        while len(self.pts) > 2:
            straight = np.flatnonzero(self.angles()[1:-1] < _STRAIGHT_RAD) + 1
            if straight.size == 0:
                return
            k = int(straight[0])  # one at a time: removing a vertex changes its neighbours' angles
            del self.pts[k], self.radius[k], self.stop[k]

    def replace(self, j0: int, j1: int, new_pts: list[FloatArray], new_r: float) -> None:
        """Replace vertices j0..j1 (inclusive) by ``new_pts``."""
        n = len(new_pts)
        self.pts[j0 : j1 + 1] = new_pts
        self.radius[j0 : j1 + 1] = [new_r] * n
        self.stop[j0 : j1 + 1] = [False] * n


def _try_fix_segment(c: _Corners, j: int, field_: ClearanceField) -> bool:
    """Make room on segment j (too short for its tangents): merge or drop a corner if still free."""
    last = len(c.pts) - 1
    old_span = (max(j - 1, 0), min(j + 2, last))
    old_clear = _path_clearance(field_, np.array(c.pts[old_span[0] : old_span[1] + 1]))
    floor = max(0.5 * old_clear, _MIN_FREE_M)
    options: list[tuple[int, int, list[FloatArray]]] = []
    if 1 <= j and j + 1 <= last - 1:
        d1 = c.pts[j] - c.pts[j - 1]
        d2 = c.pts[j + 2] - c.pts[j + 1]
        ab = _line_intersection(c.pts[j - 1], d1, c.pts[j + 2], d2)
        if ab is not None and ab[0] > 0.0 and ab[1] < 0.0:
            options.append((j, j + 1, [c.pts[j - 1] + ab[0] * d1]))
    if 1 <= j:
        options.append((j, j, []))
    if j + 1 <= last - 1:
        options.append((j + 1, j + 1, []))
    for j0, j1, new in options:
        cand = c.pts[j0 - 1 : j0] + new + c.pts[j1 + 1 : j1 + 2]
        if _path_clearance(field_, np.array(cand)) >= floor:
            r = max(c.radius[j0 : j1 + 1])
            if new:
                c.replace(j0, j1, new, r)
            else:
                del c.pts[j0], c.radius[j0], c.stop[j0]
            return True
    return False


def _fit_corners(c: _Corners, min_radius: float, field_: ClearanceField) -> None:
    """Shrink, merge or stop corners until every segment holds its two tangent lengths."""
    for _ in range(10 * len(c.pts) + 10):
        c.drop_straight()
        tan = c.tangents()
        lens = c.seg_lens()
        bad = [int(j) for j in np.flatnonzero(tan[:-1] + tan[1:] > lens + 1e-12)]
        if not bad:
            return
        changed = False
        for j in bad:  # shrink radii toward min_radius in proportion
            f = lens[j] / (tan[j] + tan[j + 1])
            for k in (j, j + 1):
                if 0 < k < len(c.pts) - 1 and not c.stop[k] and c.radius[k] > min_radius:
                    c.radius[k] = max(min_radius, c.radius[k] * f * (1.0 - 1e-9))
                    changed = True
        if changed:
            continue
        j = bad[0]
        if _try_fix_segment(c, j, field_):
            continue
        ends = [k for k in (j, j + 1) if 0 < k < len(c.pts) - 1 and not c.stop[k]]
        k = max(ends, key=c.tangent)
        c.stop[k] = True
    raise PlanningError("could not fit the corner arcs of the route")  # pragma: no cover - bounded loop


def _arc_at(c: _Corners, k: int) -> tuple[ArcSegment, FloatArray, FloatArray]:
    """The fillet arc at vertex k and its tangent points (A on the way in, B on the way out)."""
    prev, p, nxt = c.pts[k - 1], c.pts[k], c.pts[k + 1]
    x1, y1, x2, y2 = _units(prev, p, nxt)  # Python floats: the same arithmetic as on numpy vectors
    cross = x1 * y2 - y1 * x2
    theta, sign = math.atan2(abs(cross), x1 * x2 + y1 * y2), (1.0 if cross >= 0.0 else -1.0)
    r = c.radius[k]
    t_len = r * math.tan(theta / 2.0)
    px, py = float(p[0]), float(p[1])
    ax, ay = px - t_len * x1, py - t_len * y1
    sr = sign * r
    cx, cy = ax + sr * -y1, ay + sr * x1
    arc = ArcSegment((cx, cy), r, math.atan2(ay - cy, ax - cx), sign * theta)
    return arc, np.array([ax, ay]), np.array([px + t_len * x2, py + t_len * y2])


def fillet_route(
    points: ArrayLike, radii_m: ArrayLike, min_radius_m: float, field_: ClearanceField
) -> list[Segment]:
    """Lines, tangent arcs and stop-and-turn corners for the polyline ``points`` (see module doc).

    ``radii_m`` is the desired radius at each vertex (ends ignored), each ≥ ``min_radius_m``.
    """
    pts = dedupe_polyline(points)
    if len(pts) < 2:
        raise PlanningError("the route has no length: start and goal coincide")
    r = np.maximum(np.asarray(radii_m, dtype=float), min_radius_m)
    c = _Corners([p.copy() for p in pts], [float(x) for x in r], [False] * len(pts))
    memo = memo_of(field_)
    arcs: dict[object, ArcSegment] = {} if memo is None else memo
    for _ in range(2 * len(pts) + 2):
        _fit_corners(c, min_radius_m, field_)
        corners = [k for k in range(1, len(c.pts) - 1) if not c.stop[k]]
        if not corners:
            break
        floors = _arc_floors(field_, [_corner_arc(c, k, arcs) for k in corners])
        redo = False
        for k, arc_floor in zip(corners, floors, strict=True):
            if arc_floor <= _MIN_FREE_M:
                if c.radius[k] > min_radius_m:
                    c.radius[k] = min_radius_m
                else:
                    c.stop[k] = True
                redo = True
        if not redo:
            break
    return _segments_from_corners(c)


def _corner_arc(c: _Corners, k: int, known: dict[object, ArcSegment]) -> ArcSegment:
    """``_arc_at(c, k)``'s arc, memoized by the corner's three vertices and radius (the corner loop
    asks again for every unchanged corner each round, and the planner's routes share corners)."""
    key = ("corner_arc", *c.pts[k - 1].tolist(), *c.pts[k].tolist(), *c.pts[k + 1].tolist(), c.radius[k])
    arc = known.get(key)
    if arc is None:
        arc = known[key] = _arc_at(c, k)[0]
    return arc


def _arc_floors(field_: ClearanceField, arcs: list[ArcSegment]) -> list[float]:
    """Lower bound of the clearance on each arc: probes every _PROBE_STEP_M, min (c_i + c_{i+1} − Δ)/2.

    All new arcs' probes go in one clearance query; bounds are memoized per arc on the field (the
    corner loop re-probes unchanged arcs, and the planner's candidate routes share most arcs).
    """
    memo = memo_of(field_)
    known = {} if memo is None else memo
    todo = [arc for arc in dict.fromkeys(arcs) if ("arc_floor", arc) not in known]
    if todo:
        probes = []
        for arc in todo:
            n = max(2, math.ceil(arc.length_m / _PROBE_STEP_M) + 1)
            probes.append((arc.point_at(np.linspace(0.0, arc.length_m, n)), arc.length_m / (n - 1)))
        clear = np.asarray(field_.clearance(np.concatenate([p for p, _ in probes])), dtype=float)
        offset = 0
        for arc, (p, step) in zip(todo, probes, strict=True):
            ck = clear[offset : offset + len(p)]
            offset += len(p)
            known[("arc_floor", arc)] = float(np.min(0.5 * (ck[:-1] + ck[1:] - step)))
    return [known[("arc_floor", arc)] for arc in arcs]


def _segments_from_corners(c: _Corners) -> list[Segment]:
    segs: list[Segment] = []
    cursor = c.pts[0]

    def line_to(p: FloatArray) -> None:
        nonlocal cursor
        if math.hypot(*(p - cursor)) > 1e-9:
            segs.append(LineSegment((float(cursor[0]), float(cursor[1])), (float(p[0]), float(p[1]))))
        cursor = p

    for k in range(1, len(c.pts) - 1):
        if c.stop[k]:
            line_to(c.pts[k])
            theta, sign = _turn(c.pts[k - 1], c.pts[k], c.pts[k + 1])
            d = c.pts[k] - c.pts[k - 1]
            segs.append(
                TurnInPlace((float(c.pts[k][0]), float(c.pts[k][1])), math.atan2(d[1], d[0]), sign * theta)
            )
            continue
        arc, a, b = _arc_at(c, k)
        line_to(a)
        if arc.length_m > 1e-9:
            segs.append(arc)
        cursor = b
    line_to(c.pts[-1])
    return segs


def _corner_speeds(pts: FloatArray, robot: Robot, field_: ClearanceField) -> FloatArray:
    """Speed at each vertex of the maximal profile on the raw polyline (for choosing r_min(v))."""
    lines = [LineSegment(tuple(pts[i]), tuple(pts[i + 1])) for i in range(len(pts) - 1)]
    s, lim, _ = leg_grid(lines, 0.0, robot, field_, 2.0 * GRID_STEP_M)  # type: ignore[arg-type]
    v = max_velocity_profile(s, np.maximum(lim, 0.0), robot.accel_mps2, robot.decel_mps2)
    vertex_s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
    return np.interp(vertex_s, s, v)


def build_geometry(
    polyline: ArrayLike,
    field_: ClearanceField,
    robot: Robot,
    start_heading_rad: float | None = None,
    goal_heading_rad: float | None = None,
) -> list[Segment]:
    """Simplify, fillet and add the turns in place at start and goal (see the module docstring)."""
    pts = simplify_polyline(polyline, field_)
    if len(pts) < 2 or float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) < 1e-9:
        raise PlanningError("the route has no length: start and goal coincide")
    min_r = fillet_min_radius(robot)
    radii = np.full(len(pts), min_r)
    if robot.max_lateral_accel_mps2 is not None and len(pts) > 2:
        v_corner = _corner_speeds(pts, robot, field_)
        radii = np.maximum(radii, v_corner**2 / robot.max_lateral_accel_mps2)
    segs = fillet_route(pts, radii, min_r, field_)
    if start_heading_rad is not None:
        sweep = wrap_angle(start_heading(segs[0]) - start_heading_rad)
        if abs(sweep) > 1e-6:
            segs.insert(
                0, TurnInPlace((float(pts[0][0]), float(pts[0][1])), wrap_angle(start_heading_rad), sweep)
            )
    if goal_heading_rad is not None:
        h_end = end_heading(segs[-1])
        sweep = wrap_angle(goal_heading_rad - h_end)
        if abs(sweep) > 1e-6:
            segs.append(TurnInPlace((float(pts[-1][0]), float(pts[-1][1])), h_end, sweep))
    return segs
