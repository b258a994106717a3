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

import itertools
import math
from collections.abc import Iterable
from typing import NamedTuple

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from create_vc.braking import braking_distance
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
#: numpy reductions called as ufunc methods: the same operations as np.cumsum / ndarray.min without
#: their Python wrappers (quick_time calls them ~20 times per estimate).
_accumulate = np.add.accumulate
_min = np.minimum.reduce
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


class _Piece(NamedTuple):
    """One straight piece's estimate samples (``_SampledField.pieces``)."""

    #: min(clearance, cap) at its ⌈|ab|/ESTIMATE_STEP_M⌉ + 1 evenly spaced points, ends included.
    clearance: FloatArray
    #: The same without the first sample (where the piece joins the one before it).
    tail: FloatArray
    #: The fractions (0, 1] of |ab| at the samples after the first.
    fractions: FloatArray
    #: A lower bound of the clearance on ab (1-Lipschitz: min (c_i + c_{i+1} − Δ)/2).
    floor: float


class _SampledField:
    """Clearance samples along polyline pieces, cached per piece: candidates share most of their pieces.

    Clearance is capped at the braking distance from max_speed plus ``_CAP_SLACK_M`` (more clearance
    cannot raise the speed limit), so only the walls within cap + inflation of the points can matter:
    those from one box query, then brute force. A capped distance is still 1-Lipschitz, so the
    interval bounds stay valid lower bounds.

    Pieces are keyed by their ends' coordinates and measured in batches (``prefetch``): every chord a
    chord pass may check from one point, or every new piece of a polyline, in one query (issue 17: on
    small worlds the per-call overhead was most of the cost). Every value is computed elementwise, so
    a batch gives the same floats as measuring each piece alone.
    """

    def __init__(self, robot: Robot, inflation_m: float, walls: FloatArray) -> None:
        self._pieces: dict[tuple[float, ...], _Piece] = {}
        #: The smallest fillet radius and its arc speed limit, for the corner caps of ``quick_time``.
        self.corner_radius_m = fillet_min_radius(robot)
        self.corner_speed_mps = arc_speed_limit(self.corner_radius_m, robot)
        self._even: dict[int, FloatArray] = {}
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

    def prefetch(self, rows: list[list[float]], pairs: Iterable[tuple[int, int]]) -> None:
        """Measure the pieces rows[i] → rows[j] of ``pairs`` that are not known yet, all at once."""
        self.measure((*rows[i], *rows[j]) for i, j in pairs)

    def measure(self, keys: Iterable[tuple[float, ...]]) -> None:
        """Measure the pieces (x_a, y_a, x_b, y_b) of ``keys`` that are not known yet, all at once.

        With few walls every point of every piece goes in one brute-force block; with a wall tree each
        piece keeps its own box query (one box around far-apart pieces would hold too many walls).
        """
        todo = dict.fromkeys(k for k in keys if k not in self._pieces)
        if not todo:
            return
        ends = np.array(list(todo), dtype=float)  # (m, 4): x_a, y_a, x_b, y_b
        a, ab = ends[:, :2], ends[:, 2:] - ends[:, :2]
        lengths = np.hypot(ab[:, 0], ab[:, 1]).tolist()
        counts = [max(1, math.ceil(x / ESTIMATE_STEP_M)) for x in lengths]
        sizes = [n + 1 for n in counts]
        f = np.concatenate([self._even_fractions(n) for n in counts])
        # a + f·(b − a) at each piece's fractions: per element the same two operations as piece by piece.
        pts = np.repeat(a, sizes, axis=0) + f[:, None] * np.repeat(ab, sizes, axis=0)
        offsets = np.cumsum([0, *sizes]).tolist()
        if self._tree is None:
            clear = self.clearance(pts)
        else:
            clear = np.concatenate([self.clearance(pts[lo:hi]) for lo, hi in itertools.pairwise(offsets)])
        # Floors of all pieces at once: (c_i + c_{i+1} − step)/2 on every pair of samples, the pairs that
        # straddle two pieces left out (+inf), then a minimum per piece.
        steps = np.repeat(np.array([x / n for x, n in zip(lengths, counts, strict=True)]), sizes)
        pair = clear[:-1] + clear[1:]
        pair -= steps[:-1]
        pair *= 0.5
        pair[np.array(offsets[1:-1], dtype=np.intp) - 1] = math.inf
        floors = np.minimum.reduceat(pair, offsets[:-1]).tolist()
        for key, n, lo, hi, floor in zip(todo, counts, offsets[:-1], offsets[1:], floors, strict=True):
            c = clear[lo:hi]
            self._pieces[key] = _Piece(c, c[1:], self._even_fractions(n)[1:], floor)

    def pieces(self, rows: list[list[float]]) -> list[_Piece]:
        """The pieces of the polyline ``rows`` in order (the unknown ones measured first, at once)."""
        known = self._pieces
        keys = [(*p, *q) for p, q in itertools.pairwise(rows)]
        if not all(k in known for k in keys):
            self.prefetch(rows, ((k, k + 1) for k in range(len(rows) - 1)))
        return [known[k] for k in keys]

    def piece(self, a: FloatArray, b: FloatArray) -> FloatArray:
        """Clearance at the ⌈|ab|/ESTIMATE_STEP_M⌉ + 1 evenly spaced points of ab, ends included."""
        return self.pieces([a.tolist(), b.tolist()])[0].clearance

    def chord_floor(self, a: FloatArray, b: FloatArray) -> float:
        """A lower bound of the clearance on ab (1-Lipschitz: min (c_i + c_{i+1} − Δ)/2)."""
        return self.floor_of((*a.tolist(), *b.tolist()))

    def floor_at(self, rows: list[list[float]], i: int, j: int) -> float:
        """``chord_floor(rows[i], rows[j])`` (prefetch first to measure several at once)."""
        return self.floor_of((*rows[i], *rows[j]))

    def floor_of(self, key: tuple[float, ...]) -> float:
        """The clearance floor of the piece (x_a, y_a, x_b, y_b) (``chord_floor``)."""
        piece = self._pieces.get(key)
        if piece is None:
            self.measure((key,))
            piece = self._pieces[key]
        return piece.floor

    def _even_fractions(self, n: int) -> FloatArray:
        """``even_samples(1.0, n)``, cached by n: where a piece's clearance is sampled, and (without the
        0) the fractions of its length at the estimate's s grid (the same floats as the
        ``np.linspace(0, 1, n + 1)[1:]`` it used to be)."""
        f = self._even.get(n)
        if f is None:
            f = self._even[n] = even_samples(1.0, n)
        return f


def quick_time(
    pts: FloatArray, field_: _SampledField, robot: Robot, start_heading_rad: float | None = None
) -> float:
    """Estimated travel time (s) of the polyline: its maximal profile, corners capped, plus the start turn.

    Corners are capped at the arc speed limit of the smallest fillet radius (the builder may use a
    larger one); inf when the polyline touches an obstacle.

    It runs thousands of times per plan on polylines of ~15 points (issue 17), so the per-vertex work
    is on Python floats (+, −, ×, ÷ and comparisons: the same IEEE results as numpy's) and numpy is
    called once per array operation; arctan2, tan and hypot stay numpy's own (libm's may differ).
    """
    sampled = field_
    d = pts[1:] - pts[:-1]  # np.diff's own operation
    seg = np.hypot(d[:, 0], d[:, 1])
    seg_l = seg.tolist()
    if min(seg_l) < 1e-9:
        return math.inf
    rows = pts.tolist()
    pieces = sampled.pieces(rows)
    s_v = np.zeros(seg.size + 1)
    _accumulate(seg, out=s_v[1:])  # np.cumsum
    # The samples: s_v[k] + |seg k|·f at each piece's fractions f (per element as numpy did per piece).
    sizes = np.array([p.fractions.size for p in pieces])
    c = np.concatenate([pieces[0].clearance, *[p.tail for p in pieces[1:]]])
    s = np.empty(c.size)
    s[0] = 0.0
    np.multiply(seg.repeat(sizes), np.concatenate([p.fractions for p in pieces]), out=s[1:])
    s[1:] += s_v[:-1].repeat(sizes)
    ds = s[1:] - s[:-1]
    c_int = c[:-1] + c[1:]
    c_int -= ds
    c_int *= 0.5
    if not _min(c_int) > 0.0:  # touches an obstacle (NaN too: the profile would refuse it)
        return math.inf
    # c_node = min of the intervals next to each node; lim = min(stoppable_speed(c_node), max_speed)
    # (c_node > 0, so braking.stoppable_speed's clamp at 0 is the identity).
    lim = np.empty(c.size)
    lim[0], lim[-1] = c_int[0], c_int[-1]
    np.minimum(c_int[:-1], c_int[1:], out=lim[1:-1])
    decel, t_r = robot.decel_mps2, robot.reaction_time_s
    lim *= 2.0
    lim /= decel
    lim += t_r * t_r
    np.sqrt(lim, out=lim)
    lim -= t_r
    lim *= decel
    np.minimum(lim, robot.max_speed_mps, out=lim)
    stops_s = 0.0
    if len(pts) > 2:
        stops_s = _corner_caps(d.tolist(), seg_l, s_v.tolist(), s, lim, sampled, robot)
    total = _profile_total_s(s, ds, lim, robot.accel_mps2, robot.decel_mps2) + stops_s
    if start_heading_rad is not None:
        sweep = wrap_angle(math.atan2(d[0, 1], d[0, 0]) - start_heading_rad)
        if abs(sweep) > 1e-6:
            total += turn_duration_s(sweep, robot)
    return total


def _corner_caps(
    d: list[list[float]],
    seg: list[float],
    s_v: list[float],
    s: FloatArray,
    lim: FloatArray,
    sampled: _SampledField,
    robot: Robot,
) -> float:
    """Cap ``lim`` at the polyline's corners (in place); returns the time of its stop-and-turn corners.

    Corners are capped at the arc speed of the smallest fillet radius over a tangent length r·tan(θ/2)
    each side; where two tangents do not fit on their segment the builder stops and turns in place at
    the sharper corner (trajectory.fillet_route), so the estimate does too.
    """
    u = [(dx / sk, dy / sk) for (dx, dy), sk in zip(d, seg, strict=True)]
    cross = [abs(ax * by - ay * bx) for (ax, ay), (bx, by) in itertools.pairwise(u)]
    dot = [ax * bx + ay * by for (ax, ay), (bx, by) in itertools.pairwise(u)]
    bend = np.arctan2(cross, dot)
    bends = bend.tolist()
    r, v_arc = sampled.corner_radius_m, sampled.corner_speed_mps
    half_tan = np.tan([min(b, 3.0) / 2.0 for b in bends]).tolist()
    tan = [0.0, *[r * x if b > 1e-3 else 0.0 for x, b in zip(half_tan, bends, strict=True)], 0.0]
    last = len(tan) - 1
    # Fit check between consecutive real corners (densified collinear points are no corners).
    corners = [k for k in range(1, last) if tan[k] > 0.0]
    ends = [0, *corners, last]
    stop = set()
    for a, b in itertools.pairwise(ends):
        if tan[a] + tan[b] > (s_v[b] - s_v[a]) + 1e-12:
            j = a if tan[a] >= tan[b] else b
            if 0 < j < last:
                stop.add(j)
    # Arcs: every sample within a tangent length of the corner is capped at v_arc; stop-and-turn corners
    # get a near-rest sample, which no arc cap can raise.
    arcs = [k for k in corners if k not in stop]
    if arcs:  # every sample in [lo, hi) of an arc (np.searchsorted's left side)
        bounds = s.searchsorted([s_v[k] - tan[k] for k in arcs] + [s_v[k] + tan[k] for k in arcs]).tolist()
        capped = np.zeros(s.size, dtype=bool)
        for lo, hi in zip(bounds[: len(arcs)], bounds[len(arcs) :], strict=True):
            capped[lo:hi] = True
        np.minimum(lim, v_arc, out=lim, where=capped)
    stops_s = 0.0
    for k in corners:
        if k in stop:
            lim[int(s.searchsorted(s_v[k] - 1e-9))] = 1e-6  # a near-rest sample: the profile brakes
            stops_s += turn_duration_s(bends[k - 1], robot)
    return stops_s


def _profile_total_s(
    s: FloatArray, ds: FloatArray, lim: FloatArray, accel_mps2: float, decel_mps2: float
) -> float:
    """profile_times(s, max_velocity_profile(s, lim, accel, decel))[-1], or inf where the profile
    cannot be built (max_velocity_profile's errors), without its argument checks: the same operations
    in the same order, so the same float (quick_time runs thousands of times per plan, issue 17).
    ``ds`` is np.diff(s); ``lim`` is free of NaN (quick_time's clearance check)."""
    if s.size < 2 or _min(ds) <= 0.0 or (s.size > 2 and _min(lim[1:-1]) <= 0.0):
        return math.inf
    if lim[0] < -1e-12 or lim[-1] < -1e-12:  # pragma: no cover - as the profile
        return math.inf
    # np.maximum(lim, 0.0) ** 2: the interior is > 0 (checked above) and both ends are set to 0.
    u_lim = lim * lim
    u_lim[0] = 0.0
    u_lim[-1] = 0.0
    fwd = 2.0 * accel_mps2 * s
    u_lim -= fwd
    u = np.minimum.accumulate(u_lim)
    u += fwd
    back = 2.0 * decel_mps2 * (s[-1] - s)
    u_b = np.minimum.accumulate((u - back)[::-1])[::-1]
    u_b += back
    np.minimum(u, u_b, out=u)
    np.maximum(u, 0.0, out=u)
    v = np.sqrt(u, out=u)
    v[0] = v[-1] = 0.0
    vsum = v[:-1] + v[1:]
    if _min(vsum) <= 0.0:  # at rest across an interval: profile_times' own error
        profile_times(s, v)
    ds2 = ds * 2.0
    ds2 /= vsum
    return float(_accumulate(ds2)[-1])  # np.cumsum(2Δs / (v_0 + v_1))[-1]: the same running sum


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
    path_t: float | None = None,
) -> tuple[FloatArray, float]:
    """Greedy pass: from each point keep the best time-improving chord among the farthest few free ones.

    Chords start at point ``first`` or later, so a start run's first piece is kept. The chords a point
    may check (the first ``CHECKS_PER_POINT`` within ``MAX_CHORD_M``) are measured in one batch.
    ``path_t``: ``quick_time`` of ``path``, if the caller has it already.
    """
    best_t = quick_time(path, field_, robot, start_heading_rad) if path_t is None else path_t
    rows = path.tolist()
    i = first
    while i < len(path) - 2 and budget.left > 0:
        tried = checked = 0
        best_j, best_cand = -1, path
        span = path - path[i]
        near = (np.hypot(span[:, 0], span[:, 1]) <= MAX_CHORD_M).tolist()
        reach = [j for j in range(len(path) - 1, i + 1, -1) if near[j]]
        field_.prefetch(rows, ((i, j) for j in reach[:CHECKS_PER_POINT]))
        for j in reach:
            if tried >= CHORDS_PER_POINT or checked >= CHECKS_PER_POINT or not budget.take():
                break
            checked += 1
            if field_.floor_at(rows, i, j) <= MIN_CHORD_CLEARANCE_M:
                continue
            tried += 1
            cand = np.concatenate((path[: i + 1], path[j:]))
            t = quick_time(cand, field_, robot, start_heading_rad)
            if t < best_t - 1e-6:
                best_t, best_j, best_cand = t, j, cand
        if best_j >= 0:
            path = best_cand
            rows = path.tolist()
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
    joins = range(1, min(len(path) - 1, START_JOIN_POINTS) + 1)
    path_rows = path.tolist()
    prefixes = _start_prefixes(path, start_heading_rad, fillet_min_radius(robot))
    prefix_rows = [p.tolist() for p in prefixes]
    field_.measure((*a, *b) for rows in prefix_rows for a, b in itertools.pairwise(rows))
    for prefix, rows in zip(prefixes, prefix_rows, strict=True):
        if any(field_.floor_of((*a, *b)) <= MIN_CHORD_CLEARANCE_M for a, b in itertools.pairwise(rows)):
            continue
        if budget.left - budget.cost >= 0.0:  # some join will be estimated: measure them all at once
            field_.measure((*rows[-1], *path_rows[j]) for j in joins)
        for j in joins:
            if not budget.take():
                break
            if field_.floor_of((*rows[-1], *path_rows[j])) <= MIN_CHORD_CLEARANCE_M:
                continue
            cand = np.concatenate((prefix, path[j:]))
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
    dense_t = quick_time(dense, sampled, robot, start_heading_rad)
    path, _ = _chord_pass(dense, sampled, robot, start_heading_rad, budget, path_t=dense_t)
    out = [path] if len(path) < len(dense) else []  # no chord taken: nothing new to realize
    if start_heading_rad is not None:
        # Start runs join the plain route (its points are where the start may meet it), then get their
        # own chord pass from the join on.
        runs = _start_runs(dense, sampled, robot, start_heading_rad, _Budget(START_BUDGET, pts))
        for t, cand in runs[:START_CANDIDATES]:
            if t < dense_t + START_ESTIMATE_SLACK_S:
                on_route = (cand[:, None, :] == dense[None, :, :]).all(axis=2).any(axis=1)
                first = int(np.flatnonzero(on_route)[1])  # the join point (index 0 is the start)
                chords = _Budget(START_BUDGET, pts)
                out.append(_chord_pass(cand, sampled, robot, start_heading_rad, chords, first, path_t=t)[0])
    return out
