"""Time-aware shortcuts of a route polyline (``exact`` cost): chords across open floor, driven start turns.

The GVD maximises clearance, not speed: a chord that cuts a corner of open floor is shorter and often
keeps enough clearance for the same speed, and the paper's rule of leaving along the first edge costs a
turn in place at rest when the start heading is fixed. ``shorten_polyline`` proposes a few polylines
for the route, greedily and deterministically, with bounded work:

1. Chords: along the simplified polyline, densified to pieces of at most ``PIECE_M``, from each point
   try the farthest few points reachable by a free chord (at most ``MAX_CHORD_M`` long) and keep the
   one that lowers the estimated time most (``quick_time``: the maximal profile on the polyline under
   the braking limit, corners capped at the arc speed of the smallest fillet radius, corners whose
   tangents cannot fit costed as stop-and-turn, plus the start turn in place).
2. Start: with a start heading given, the best (by estimate) of a few prefixes that leave along that
   heading (a straight run, or a run and a side step for a U-turn) joined to one of the first route
   points, so the fillets turn the robot while it drives instead of at rest; then a chord pass on it.

The estimate only ranks: the caller (planner.shortcut_trajectory) realizes every proposal with the
ordinary trajectory builder and keeps the fastest, and only if it beats the plain trajectory, so every
trajectory rule (fillets at r_min(v), the limit curve, the certificate) applies to shortcut plans
unchanged and a shortcut never makes a plan slower.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from create_vc.braking import braking_distance, stoppable_speed
from create_vc.geometry import wrap_angle
from create_vc.mission import Robot
from create_vc.planner.clearance import point_segment_sq_distance
from create_vc.planner.field import ClearanceField
from create_vc.planner.limits import arc_speed_limit, even_samples, fillet_min_radius, turn_duration_s
from create_vc.planner.profile import profile_times
from create_vc.planner.smoothing import simplify_polyline
from create_vc.planner.workspace import Workspace

FloatArray = NDArray[np.float64]

#: Longest piece of the densified polyline (m): chords may start and end this finely along the route.
PIECE_M = 0.8
#: Grid of the time estimate (m).
ESTIMATE_STEP_M = 0.05
#: Chords estimated per polyline point (the farthest free ones), and chords checked for freedom.
CHORDS_PER_POINT = 3
CHECKS_PER_POINT = 8
#: A chord counts as free only above this clearance (m): a chord hugging a wall is never faster.
MIN_CHORD_CLEARANCE_M = 0.01
#: Lengths of the run along the start heading tried before joining the route, in smallest fillet radii
#: (just over 1 so a 90° corner's tangent fits), and the side steps of a U-turn start (a bit over 2,
#: and more for a corner right after it).
START_RUNS_R = (1.05, 2.0, 3.0)
U_TURN_STEPS_R = (2.1, 3.2)
#: Route points (from the start) a start run may join.
START_JOIN_POINTS = 8
#: Start candidates realized in full, and how much worse (s) than the chord route their estimate may be.
START_CANDIDATES = 1
START_ESTIMATE_SLACK_S = 2.0
#: Start candidates estimated per call (their own budget, after the chords').
START_BUDGET = 40
#: Longest chord tried (m).
MAX_CHORD_M = 4.0
#: Up to this many walls, clearance is brute force over all of them.
_BRUTE_FORCE_WALLS = 150
#: Clearance cap above the braking distance from max_speed (m).
_CAP_SLACK_M = 0.05
#: Route length (m) whose estimate costs one unit of budget.
BUDGET_UNIT_M = 15.0
#: Upper bound on the chord checks and start candidates per call, so large worlds stay near-linear.
MAX_ESTIMATES = 160


def _densify(pts: FloatArray, piece_m: float) -> FloatArray:
    out = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = max(1, math.ceil(float(np.hypot(*(b - a))) / piece_m))
        f = even_samples(1.0, n)[1:, None]
        out.append(a[None, :] + f * (b - a)[None, :])
    return np.vstack(out)


class _SampledField:
    """Clearance samples along polyline pieces, cached per piece: candidates share most of their pieces.

    Clearance is capped at the braking distance from max_speed plus ``_CAP_SLACK_M`` (more clearance
    cannot raise the speed limit), so only the walls within cap + inflation of the points can matter:
    those from one box query, then brute force. A capped distance is still 1-Lipschitz, so the
    interval bounds stay valid lower bounds.
    """

    def __init__(self, robot: Robot, inflation_m: float, walls: FloatArray) -> None:
        self._cache: dict[bytes, FloatArray] = {}
        self._by_rows: dict[tuple[float, ...], FloatArray] = {}
        #: The smallest fillet radius and its arc speed limit, for the corner caps of ``quick_time``.
        self.corner_radius_m = fillet_min_radius(robot)
        self.corner_speed_mps = arc_speed_limit(self.corner_radius_m, robot)
        self._s_cache: dict[int, FloatArray] = {}
        self.cap_m = float(braking_distance(robot.max_speed_mps, robot.decel_mps2, robot.reaction_time_s))
        self.cap_m += _CAP_SLACK_M
        self._inflation = inflation_m
        self._walls = walls
        self._tree = shapely.STRtree(shapely.linestrings(walls)) if len(walls) > _BRUTE_FORCE_WALLS else None

    def clearance(self, p: FloatArray) -> FloatArray:
        """min(clearance, cap) at points (N, 2) (unsigned distance: callers require > 0)."""
        if self._tree is None:  # few walls: all of them is cheaper than a query
            a, b = self._walls[:, 0, :], self._walls[:, 1, :]
        else:
            reach = self.cap_m + self._inflation
            lo, hi = p.min(axis=0) - reach, p.max(axis=0) + reach
            near = self._tree.query(shapely.box(lo[0], lo[1], hi[0], hi[1]))
            if near.size == 0:
                return np.full(p.shape[0], self.cap_m)
            a, b = self._walls[near, 0, :], self._walls[near, 1, :]
        dist = np.sqrt(point_segment_sq_distance(p, a, b).min(axis=1))  # x and y planes: no einsum
        return np.minimum(dist - self._inflation, self.cap_m)

    def piece(self, a: FloatArray, b: FloatArray) -> FloatArray:
        """Clearance at the ⌈|ab|/ESTIMATE_STEP_M⌉ + 1 evenly spaced points of ab, ends included."""
        key = a.tobytes() + b.tobytes()
        c = self._cache.get(key)
        if c is None:
            n = max(1, math.ceil(float(np.hypot(*(b - a))) / ESTIMATE_STEP_M))
            f = even_samples(1.0, n)[:, None]
            c = self.clearance(a[None, :] + f * (b - a)[None, :])
            self._cache[key] = c
        return c

    def piece_at(self, pts: FloatArray, rows: list[list[float]], k: int) -> FloatArray:
        """``piece(pts[k], pts[k + 1])``, keyed by the rows' Python floats (no array slicing)."""
        key = (*rows[k], *rows[k + 1])
        c = self._by_rows.get(key)
        if c is None:
            c = self._by_rows[key] = self.piece(pts[k], pts[k + 1])
        return c

    def fractions(self, n: int) -> FloatArray:
        """The n − 1 fractions (0, 1] of n evenly spaced samples, cached by n."""
        f = self._s_cache.get(n)
        if f is None:
            f = self._s_cache[n] = np.linspace(0.0, 1.0, n)[1:]
        return f

    def chord_floor(self, a: FloatArray, b: FloatArray) -> float:
        """A lower bound of the clearance on ab (1-Lipschitz: min (c_i + c_{i+1} − Δ)/2)."""
        c = self.piece(a, b)
        step = float(np.hypot(*(b - a))) / (c.size - 1)
        return float(np.min(0.5 * (c[:-1] + c[1:] - step)))


def quick_time(
    pts: FloatArray, field_: _SampledField, robot: Robot, start_heading_rad: float | None = None
) -> float:
    """Estimated travel time (s) of the polyline: its maximal profile, corners capped, plus the start turn.

    Corners are capped at the arc speed limit of the smallest fillet radius (the builder may use a
    larger one); inf when the polyline touches an obstacle.
    """
    sampled = field_
    d = np.diff(pts, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    if float(seg.min()) < 1e-9:
        return math.inf
    s_v = np.concatenate(([0.0], np.cumsum(seg)))
    # Python floats in the loop: the same float64 arithmetic as numpy scalars, without their overhead.
    s_parts, c_parts = [np.zeros(1)], []
    rows = pts.tolist()
    for k, (sv, sk) in enumerate(zip(s_v.tolist()[:-1], seg.tolist(), strict=True)):
        ck = sampled.piece_at(pts, rows, k)
        c_parts.append(ck if k == 0 else ck[1:])
        s_parts.append(sv + sk * sampled.fractions(ck.size))
    s = np.concatenate(s_parts)
    c = np.concatenate(c_parts)
    c_int = 0.5 * (c[:-1] + c[1:] - np.diff(s))
    if float(c_int.min()) <= 0.0:
        return math.inf
    c_node = np.minimum(np.concatenate((c_int[:1], c_int)), np.concatenate((c_int, c_int[-1:])))
    lim = np.minimum(stoppable_speed(c_node, robot.decel_mps2, robot.reaction_time_s), robot.max_speed_mps)
    stops_s = 0.0
    if len(pts) > 2:
        u = d / seg[:, None]
        cross = u[:-1, 0] * u[1:, 1] - u[:-1, 1] * u[1:, 0]
        bend = np.arctan2(np.abs(cross), np.einsum("ij,ij->i", u[:-1], u[1:]))
        r, v_arc = sampled.corner_radius_m, sampled.corner_speed_mps
        # Tangent lengths r·tan(θ/2); where two do not fit on their segment the builder stops and
        # turns in place at the sharper corner (trajectory.fillet_route), so the estimate does too.
        tan = np.concatenate(([0.0], r * np.tan(np.minimum(bend, 3.0) / 2.0), [0.0]))
        tan[1:-1][bend <= 1e-3] = 0.0
        stop = np.zeros(tan.size, dtype=bool)
        # Fit check between consecutive real corners (densified collinear points are no corners).
        corners = np.flatnonzero(tan[1:-1] > 0.0) + 1
        ends = np.concatenate(([0], corners, [tan.size - 1]))
        gap = np.diff(s_v[ends])
        for kk in np.flatnonzero(tan[ends[:-1]] + tan[ends[1:]] > gap + 1e-12).tolist():
            a, b = int(ends[kk]), int(ends[kk + 1])
            j = a if tan[a] >= tan[b] else b
            if 0 < j < tan.size - 1:
                stop[j] = True
        # Arcs: every sample within a tangent length of the corner is capped at v_arc (all corners at
        # once); stop-and-turn corners get a near-rest sample, which no arc cap can raise.
        arcs = corners[~stop[corners]]
        if arcs.size:
            lo = np.searchsorted(s, s_v[arcs] - tan[arcs])
            hi = np.searchsorted(s, s_v[arcs] + tan[arcs])
            cover = np.bincount(lo, minlength=s.size + 1) - np.bincount(hi, minlength=s.size + 1)
            capped = np.cumsum(cover[:-1]) > 0
            lim[capped] = np.minimum(lim[capped], v_arc)
        for k in corners[stop[corners]].tolist():
            lim[int(np.searchsorted(s, s_v[k] - 1e-9))] = 1e-6  # a near-rest sample: the profile brakes
            stops_s += turn_duration_s(float(bend[k - 1]), robot)
    total = _profile_total_s(s, lim, robot.accel_mps2, robot.decel_mps2) + stops_s
    if start_heading_rad is not None:
        sweep = wrap_angle(math.atan2(d[0, 1], d[0, 0]) - start_heading_rad)
        if abs(sweep) > 1e-6:
            total += turn_duration_s(sweep, robot)
    return total


def _profile_total_s(s: FloatArray, lim: FloatArray, accel_mps2: float, decel_mps2: float) -> float:
    """profile_times(s, max_velocity_profile(s, lim, accel, decel))[-1], or inf where the profile
    cannot be built (max_velocity_profile's errors), without its argument checks: the same operations
    in the same order, so the same float (quick_time runs thousands of times per plan, issue 17)."""
    ds = np.diff(s)
    if s.size < 2 or float(ds.min()) <= 0.0 or (s.size > 2 and float(lim[1:-1].min()) <= 0.0):
        return math.inf
    if np.isnan(lim).any() or lim[0] < -1e-12 or lim[-1] < -1e-12:  # pragma: no cover - as the profile
        return math.inf
    u_lim = np.maximum(lim, 0.0) ** 2
    u_lim[0] = 0.0
    u_lim[-1] = 0.0
    fwd = 2.0 * accel_mps2 * s
    u = fwd + np.minimum.accumulate(u_lim - fwd)
    back = 2.0 * decel_mps2 * (s[-1] - s)
    u_b = back + np.minimum.accumulate((u - back)[::-1])[::-1]
    v = np.sqrt(np.maximum(np.minimum(u, u_b), 0.0))
    v[0] = v[-1] = 0.0
    vsum = v[:-1] + v[1:]
    if float(vsum.min()) <= 0.0:  # at rest across an interval: profile_times' own error
        profile_times(s, v)
    return float(np.cumsum(2.0 * ds / vsum)[-1])


class _Budget:
    """Work left, in estimates of a route up to ``BUDGET_UNIT_M`` long (longer routes cost more each)."""

    def __init__(self, n: float, path: FloatArray) -> None:
        self.left = float(n)
        length = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
        self.cost = max(1.0, length / BUDGET_UNIT_M)

    def take(self) -> bool:
        self.left -= self.cost
        return self.left >= 0.0


def _chord_pass(
    path: FloatArray,
    field_: _SampledField,
    robot: Robot,
    start_heading_rad: float | None,
    budget: _Budget,
    first: int = 0,
) -> tuple[FloatArray, float]:
    """Greedy pass: from each point keep the best time-improving chord among the farthest few free ones.

    Chords start at point ``first`` or later, so a start run's first piece is kept.
    """
    best_t = quick_time(path, field_, robot, start_heading_rad)
    i = first
    while i < len(path) - 2 and budget.left > 0:
        tried = checked = 0
        best_j, best_cand = -1, path
        for j in range(len(path) - 1, i + 1, -1):
            if float(np.hypot(*(path[j] - path[i]))) > MAX_CHORD_M:
                continue
            if tried >= CHORDS_PER_POINT or checked >= CHECKS_PER_POINT or not budget.take():
                break
            checked += 1
            if field_.chord_floor(path[i], path[j]) <= MIN_CHORD_CLEARANCE_M:
                continue
            tried += 1
            cand = np.vstack((path[: i + 1], path[j:]))
            t = quick_time(cand, field_, robot, start_heading_rad)
            if t < best_t - 1e-6:
                best_t, best_j, best_cand = t, j, cand
        if best_j >= 0:
            path = best_cand
        i += 1
    return path, best_t


def _start_prefixes(path: FloatArray, start_heading_rad: float, min_radius_m: float) -> list[FloatArray]:
    """Candidate first vertices that leave along the start heading: one run, or run + side step (U-turn)."""
    p0 = path[0]
    u = np.array([math.cos(start_heading_rad), math.sin(start_heading_rad)])
    left = np.array([-u[1], u[0]])
    runs = [f * min_radius_m for f in START_RUNS_R]
    out = [np.vstack((p0, p0 + run * u)) for run in runs]
    for run in runs:
        for side in (1.0, -1.0):
            for step in U_TURN_STEPS_R:
                q1 = p0 + run * u
                out.append(np.vstack((p0, q1, q1 + side * step * min_radius_m * left)))
    return out


def _start_runs(
    path: FloatArray, field_: _SampledField, robot: Robot, start_heading_rad: float, budget: _Budget
) -> list[tuple[float, FloatArray]]:
    """Polylines that start along the start heading and join the route, with their estimates, best first."""
    found: list[tuple[float, FloatArray]] = []
    for prefix in _start_prefixes(path, start_heading_rad, fillet_min_radius(robot)):
        pieces = zip(prefix[:-1], prefix[1:], strict=True)
        if any(field_.chord_floor(a, b) <= MIN_CHORD_CLEARANCE_M for a, b in pieces):
            continue
        for j in range(1, min(len(path) - 1, START_JOIN_POINTS) + 1):
            if not budget.take():
                break
            if field_.chord_floor(prefix[-1], path[j]) <= MIN_CHORD_CLEARANCE_M:
                continue
            cand = np.vstack((prefix, path[j:]))
            t = quick_time(cand, field_, robot, start_heading_rad)
            if math.isfinite(t):
                found.append((t, cand))
    found.sort(key=lambda item: item[0])
    return found


def shorten_polyline(
    polyline: ArrayLike,
    field_: ClearanceField,
    workspace: Workspace,
    robot: Robot,
    start_heading_rad: float | None = None,
    max_estimates: float | None = None,
) -> list[FloatArray]:
    """Proposed polylines for the route (see the module docstring), possibly none.

    The chord-shortened route, if any chord was taken; with a start heading, up to
    ``START_CANDIDATES`` more that start along it. The caller realizes each and keeps the fastest,
    since the estimate only ranks them.
    """
    pts = simplify_polyline(polyline, field_)
    if len(pts) < 2:
        return []
    budget = _Budget(MAX_ESTIMATES if max_estimates is None else max_estimates, pts)
    walls = np.asarray(workspace.wall_segments, dtype=float)
    sampled = _SampledField(robot, float(workspace.inflation_m), walls)
    dense = _densify(pts, PIECE_M)
    path, _ = _chord_pass(dense, sampled, robot, start_heading_rad, budget)
    out = [path] if len(path) < len(dense) else []  # no chord taken: nothing new to realize
    if start_heading_rad is not None:
        # Start runs join the plain route (its points are where the start may meet it), then get their
        # own chord pass from the join on.
        base_t = quick_time(dense, sampled, robot, start_heading_rad)
        runs = _start_runs(dense, sampled, robot, start_heading_rad, _Budget(START_BUDGET, pts))
        for t, cand in runs[:START_CANDIDATES]:
            if t < base_t + START_ESTIMATE_SLACK_S:
                on_route = (cand[:, None, :] == dense[None, :, :]).all(axis=2).any(axis=1)
                first = int(np.flatnonzero(on_route)[1])  # the join point (index 0 is the start)
                chords = _Budget(START_BUDGET, pts)
                out.append(_chord_pass(cand, sampled, robot, start_heading_rad, chords, first)[0])
    return out
