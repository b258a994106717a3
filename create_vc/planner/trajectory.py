"""Trajectories: a route turned into lines, corner arcs and turns in place, with its maximal v(s) profile.

How a route polyline becomes a trajectory (``build_trajectory``):

1. Simplify: Douglas-Peucker with a 3 cm tolerance; a chord replaces a run of vertices only if it
   stays in free space (known from the route's own clearance when the run projects monotonically onto
   the chord, else by an exact segment query), so the dense 2 cm chords of parabolic GVD edges
   collapse to a few lines.
2. Fillet (paper §6.2): every corner gets a circular arc tangent to both sides. Its radius is
   min_turn_radius (at least half the wheel base), or with max_lateral_accel set, r_min(v) =
   max(min_turn_radius, v²/a_lat) at the speed a first profile on the simplified polyline reaches
   there. Tangent lengths must fit in the adjacent segments: radii shrink (never below the minimum),
   corners with too short a segment between them are merged (outer lines extended to their
   intersection, or a vertex dropped) when the new lines are free, and a corner that still cannot be
   rounded, or whose arc would leave free space, becomes a stop-and-turn: brake to rest, turn in place.
3. Profile: the final geometry is sampled every ≤ 1 cm; the limit curve is min(v_lim, max_speed,
   √(a_lat·R) on arcs, 0.5/(1 + b/(2R)) on arcs), so any radius ≥ min_turn_radius is consistent with
   r_min(v) and no profile/radius iteration is needed. The last term keeps the outer wheel, which runs
   at v·(1 + b/(2R)) (b the wheel base), within the firmware's 0.5 m/s per wheel, so the executive never
   has to cap a planned arc speed. v_lim uses a lower bound of the clearance over each grid
   interval, (c_i + c_{i+1} − Δs)/2 (clearance is 1-Lipschitz), so the braking constraint holds between
   samples too (at a cost of at most half a grid step of clearance, plus a 2 µm slack that absorbs
   the rounding of plan files). Each leg between rests is
   profiled by ``max_velocity_profile`` with v = 0 at both ends.
4. Turns in place (at rest: at the start when the mission's start heading differs from the first
   segment's, at stop-and-turn corners, and at the goal when a goal heading is given) follow a
   trapezoidal angular-rate profile: each wheel accelerates at min(accel, decel) up to
   ``SPIN_WHEEL_SPEED_MPS`` (capped by max_speed), with the model's wheel base.

``certify`` re-checks the finished trajectory against the real clearance at dense samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from create_vc.braking import braking_distance, stoppable_speed
from create_vc.errors import PlanningError
from create_vc.mission import Robot
from create_vc.planner.clearance import PathClearance
from create_vc.planner.profile import max_velocity_profile, profile_times
from firmware_protocol.commands import MAX_WHEEL_SPEED_MM_S
from firmware_protocol.models import geometry

Vec = tuple[float, float]
FloatArray = NDArray[np.float64]

#: Distance between profile samples along the final geometry (m).
GRID_STEP_M = 0.01
#: Douglas-Peucker tolerance for the route polyline (m).
SIMPLIFY_TOLERANCE_M = 0.03
#: Wheel separation per model (m); OI facts: Create 1 258 mm (libcreate), Create 2 235 mm.
WHEEL_BASE_M = {m: geometry(m).wheel_base_m for m in ("create1", "create2")}
#: The firmware's per-wheel speed limit (m/s): Drive (137) and Drive Direct (145) accept ±500 mm/s.
MAX_WHEEL_SPEED_MPS = MAX_WHEEL_SPEED_MM_S / 1000.0
#: Wheel speed cap while spinning in place (m/s); a gentle spin keeps odometry reliable.
SPIN_WHEEL_SPEED_MPS = 0.2
#: Clearance held back by the profile (m): absorbs the µm-rounding of plan files (1e-6 per number), so
#: a plan re-profiled from its file still certifies with the 1e-9 m tolerance.
CLEARANCE_SLACK_M = 2e-6
#: Segments must join within this (m, or rad for the heading) to count as continuous.
JOIN_TOL = 1e-5
#: Turning angles below this are treated as straight (rad).
_STRAIGHT_RAD = 1e-6
_TWO_PI = 2.0 * math.pi


class ClearanceField(Protocol):
    """Anything that gives the robot's clearance (m, negative when not free) at points (N, 2)."""

    def clearance(self, points: ArrayLike) -> FloatArray: ...


def wrap_angle(angle_rad: float) -> float:
    """The angle wrapped into (−π, π]."""
    a = math.fmod(angle_rad + math.pi, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - math.pi


# ----------------------------------------------------------------------------------------- segments


@dataclass(frozen=True)
class LineSegment:
    """A straight piece from ``start`` to ``end`` (m)."""

    start: Vec
    end: Vec

    @property
    def length_m(self) -> float:
        return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])

    @property
    def heading_rad(self) -> float:
        return math.atan2(self.end[1] - self.start[1], self.end[0] - self.start[0])

    def point_at(self, s: ArrayLike) -> FloatArray:
        """Points (N, 2) at arc lengths ``s`` from the start."""
        f = np.atleast_1d(np.asarray(s, dtype=float)) / max(self.length_m, 1e-300)
        a, b = np.asarray(self.start), np.asarray(self.end)
        return a[None, :] + f[:, None] * (b - a)[None, :]

    def heading_at(self, s: ArrayLike) -> FloatArray:
        return np.full(np.atleast_1d(np.asarray(s, dtype=float)).shape, self.heading_rad)

    def curvature_at(self, s: ArrayLike) -> FloatArray:
        """Signed curvature (1/m, CCW positive): 0 on a line."""
        return np.zeros(np.atleast_1d(np.asarray(s, dtype=float)).shape)


@dataclass(frozen=True)
class ArcSegment:
    """A circular arc: ``center``, ``radius_m``, polar angle of its start point, signed sweep (CCW > 0)."""

    center: Vec
    radius_m: float
    start_angle_rad: float
    sweep_rad: float

    @property
    def length_m(self) -> float:
        return self.radius_m * abs(self.sweep_rad)

    @property
    def _sign(self) -> float:
        return 1.0 if self.sweep_rad >= 0.0 else -1.0

    @property
    def start(self) -> Vec:
        p = self.point_at(0.0)[0]
        return (float(p[0]), float(p[1]))

    @property
    def end(self) -> Vec:
        p = self.point_at(self.length_m)[0]
        return (float(p[0]), float(p[1]))

    def _angle(self, s: ArrayLike) -> FloatArray:
        return self.start_angle_rad + self._sign * np.atleast_1d(np.asarray(s, dtype=float)) / self.radius_m

    def point_at(self, s: ArrayLike) -> FloatArray:
        ang = self._angle(s)
        return np.column_stack(
            (self.center[0] + self.radius_m * np.cos(ang), self.center[1] + self.radius_m * np.sin(ang))
        )

    def heading_at(self, s: ArrayLike) -> FloatArray:
        # The tangent is the radius direction turned by +90° (CCW arc) or −90° (CW arc).
        ang = self._angle(s) + self._sign * (math.pi / 2.0)
        return np.arctan2(np.sin(ang), np.cos(ang))

    def curvature_at(self, s: ArrayLike) -> FloatArray:
        return np.full(np.atleast_1d(np.asarray(s, dtype=float)).shape, self._sign / self.radius_m)


@dataclass(frozen=True)
class TurnInPlace:
    """A turn at rest at ``at`` from ``start_heading_rad`` by ``sweep_rad`` (CCW > 0); no length.

    ``heading_at`` gives the heading once the turn is done; ``curvature_at`` is infinite (a spin).
    """

    at: Vec
    start_heading_rad: float
    sweep_rad: float

    @property
    def length_m(self) -> float:
        return 0.0

    @property
    def end_heading_rad(self) -> float:
        return wrap_angle(self.start_heading_rad + self.sweep_rad)

    def point_at(self, s: ArrayLike) -> FloatArray:
        n = np.atleast_1d(np.asarray(s, dtype=float)).shape[0]
        return np.tile(np.asarray(self.at, dtype=float), (n, 1))

    def heading_at(self, s: ArrayLike) -> FloatArray:
        return np.full(np.atleast_1d(np.asarray(s, dtype=float)).shape, self.end_heading_rad)

    def curvature_at(self, s: ArrayLike) -> FloatArray:
        return np.full(
            np.atleast_1d(np.asarray(s, dtype=float)).shape, math.copysign(math.inf, self.sweep_rad)
        )


Segment = Union[LineSegment, ArcSegment, TurnInPlace]  # noqa: UP007 - runtime alias on 3.10
DriveSegment = Union[LineSegment, ArcSegment]  # noqa: UP007


# ------------------------------------------------------------------------------------ turn timing


def wheel_base_m(robot: Robot) -> float:
    """The robot model's wheel separation (m)."""
    return WHEEL_BASE_M.get(robot.model, WHEEL_BASE_M["create2"])


def outer_wheel_factor(radius_m: ArrayLike, robot: Robot) -> FloatArray:
    """Outer wheel speed / centre speed on an arc of radius R: 1 + b/(2R) (b the wheel base; 1 on a line).

    A differential drive at centre speed v on radius R runs its wheels at v·(1 ± b/(2R)); the outer one
    must stay within the firmware's 0.5 m/s per wheel. ``radius_m`` = inf means a straight line.
    """
    r = np.asarray(radius_m, dtype=float)
    return 1.0 + wheel_base_m(robot) / (2.0 * r)


def arc_speed_limit(radius_m: float, robot: Robot) -> float:
    """Highest centre speed on an arc of ``radius_m`` (m/s): the outer wheel at MAX_WHEEL_SPEED_MPS, and
    √(a_lat·R) when max_lateral_accel is set."""
    lim = MAX_WHEEL_SPEED_MPS / float(outer_wheel_factor(radius_m, robot))
    if robot.max_lateral_accel_mps2 is not None:
        lim = min(lim, math.sqrt(robot.max_lateral_accel_mps2 * radius_m))
    return lim


def spin_limits(robot: Robot) -> tuple[float, float]:
    """(max angular rate rad/s, angular acceleration rad/s²) for a turn in place."""
    half_base = wheel_base_m(robot) / 2.0
    wheel_speed = min(SPIN_WHEEL_SPEED_MPS, robot.max_speed_mps, MAX_WHEEL_SPEED_MPS)
    return wheel_speed / half_base, min(robot.accel_mps2, robot.decel_mps2) / half_base


def turn_duration_s(sweep_rad: float, robot: Robot) -> float:
    """Time of a rest-to-rest trapezoidal (or triangular) spin through ``sweep_rad``."""
    omega, alpha = spin_limits(robot)
    th = abs(sweep_rad)
    if th <= omega * omega / alpha:
        return 2.0 * math.sqrt(th / alpha)
    return th / omega + omega / alpha


def turn_angle_at(elapsed_s: FloatArray, sweep_rad: float, robot: Robot) -> FloatArray:
    """Angle turned (signed) after ``elapsed_s`` of the spin profile of ``turn_duration_s``."""
    omega, alpha = spin_limits(robot)
    th = abs(sweep_rad)
    total = turn_duration_s(sweep_rad, robot)
    tau = np.clip(elapsed_s, 0.0, total)
    w_peak = min(omega, math.sqrt(th * alpha))
    t_acc = w_peak / alpha
    t_cruise = total - 2.0 * t_acc
    acc_part = 0.5 * alpha * np.minimum(tau, t_acc) ** 2
    cruise_part = w_peak * np.clip(tau - t_acc, 0.0, t_cruise)
    dec_tau = np.clip(tau - t_acc - t_cruise, 0.0, t_acc)
    dec_part = w_peak * dec_tau - 0.5 * alpha * dec_tau**2
    return math.copysign(1.0, sweep_rad) * np.minimum(acc_part + cruise_part + dec_part, th)


# ------------------------------------------------------------------------------------- trajectory


@dataclass(frozen=True)
class Trajectory:
    """The final geometry and its profile on a grid of arc length ``s`` (m).

    ``s``, ``v`` (m/s), ``t`` (s), ``v_limit`` (m/s) and ``clearance`` (m) are parallel arrays. A turn
    in place is an interval with Δs = 0 and Δt > 0 at v = 0 (in the order of the TurnInPlace segments).
    """

    segments: tuple[Segment, ...]
    s: FloatArray
    v: FloatArray
    t: FloatArray
    v_limit: FloatArray
    clearance: FloatArray
    robot: Robot
    _seg_start_s: FloatArray = field(repr=False, compare=False, default_factory=lambda: np.zeros(0))

    @property
    def drive_segments(self) -> tuple[DriveSegment, ...]:
        return tuple(g for g in self.segments if not isinstance(g, TurnInPlace))

    @property
    def turns(self) -> tuple[TurnInPlace, ...]:
        return tuple(g for g in self.segments if isinstance(g, TurnInPlace))

    @property
    def travel_time_s(self) -> float:
        return float(self.t[-1])

    @property
    def length_m(self) -> float:
        return float(self.s[-1])

    @property
    def max_speed_mps(self) -> float:
        return float(np.max(self.v))

    @property
    def mean_speed_mps(self) -> float:
        return self.length_m / self.travel_time_s if self.travel_time_s > 0.0 else 0.0

    def _locate(self, s: ArrayLike) -> tuple[NDArray[np.intp], FloatArray]:
        s_arr = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, self.length_m)
        starts = self._seg_start_s
        idx = np.clip(np.searchsorted(starts, s_arr, side="right") - 1, 0, len(starts) - 1)
        return idx, s_arr - starts[idx]

    @cached_property
    def _seg_table(self) -> FloatArray:
        """Per drive segment: [is_arc, x0|cx, y0|cy, heading|start_angle, radius, sign] for vector maths."""
        rows = []
        for g in self.drive_segments:
            if isinstance(g, ArcSegment):
                rows.append([1.0, g.center[0], g.center[1], g.start_angle_rad, g.radius_m, g._sign])
            else:
                rows.append([0.0, g.start[0], g.start[1], g.heading_rad, 0.0, 0.0])
        return np.array(rows, dtype=float).reshape(-1, 6)

    def pose_at_s(self, s: ArrayLike) -> FloatArray:
        """Poses (N, 3) [x, y, heading] at arc lengths ``s`` along the drive segments."""
        idx, local = self._locate(s)
        tab = self._seg_table[idx]
        arc = tab[:, 0] > 0.5
        radius = np.where(arc, tab[:, 4], 1.0)
        ang = tab[:, 3] + tab[:, 5] * local / radius
        x = np.where(arc, tab[:, 1] + radius * np.cos(ang), tab[:, 1] + local * np.cos(tab[:, 3]))
        y = np.where(arc, tab[:, 2] + radius * np.sin(ang), tab[:, 2] + local * np.sin(tab[:, 3]))
        h = np.where(arc, ang + tab[:, 5] * (math.pi / 2.0), tab[:, 3])
        return np.column_stack((x, y, np.arctan2(np.sin(h), np.cos(h))))

    def curvature_at_s(self, s: ArrayLike) -> FloatArray:
        """Signed curvature (1/m) at arc lengths ``s`` (the later segment's at a junction)."""
        idx, _ = self._locate(s)
        tab = self._seg_table[idx]
        return np.where(tab[:, 0] > 0.5, tab[:, 5] / np.where(tab[:, 4] > 0.0, tab[:, 4], 1.0), 0.0)

    def speed_at_s(self, s: ArrayLike) -> FloatArray:
        """Planned speed at arc lengths ``s`` (constant acceleration between grid samples)."""
        s_arr = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, self.length_m)
        k = np.clip(np.searchsorted(self.s, s_arr, side="right") - 1, 0, self.s.size - 2)
        ds = self.s[k + 1] - self.s[k]
        frac = np.where(ds > 0.0, (s_arr - self.s[k]) / np.where(ds > 0.0, ds, 1.0), 1.0)
        u = self.v[k] ** 2 + frac * (self.v[k + 1] ** 2 - self.v[k] ** 2)
        return np.sqrt(np.maximum(u, 0.0))

    def state_at_t(self, times: ArrayLike) -> FloatArray:
        """States (N, 5) [t, x, y, heading, v] at the given times (exact within the profile model)."""
        tt = np.clip(np.atleast_1d(np.asarray(times, dtype=float)), 0.0, self.travel_time_s)
        n_int = self.s.size - 1
        k = np.clip(np.searchsorted(self.t, tt, side="right") - 1, 0, n_int - 1)
        ds = self.s[k + 1] - self.s[k]
        dt = self.t[k + 1] - self.t[k]
        tau = tt - self.t[k]
        v0, v1 = self.v[k], self.v[k + 1]
        acc = np.where(dt > 0.0, (v1 - v0) / np.where(dt > 0.0, dt, 1.0), 0.0)
        tau = np.minimum(tau, dt)
        s_now = np.minimum(self.s[k] + v0 * tau + 0.5 * acc * tau * tau, self.s[k + 1])
        v_now = np.clip(v0 + acc * tau, 0.0, None)
        s_now = np.where(ds > 0.0, s_now, self.s[k])
        v_now = np.where(ds > 0.0, v_now, 0.0)
        pose = self.pose_at_s(s_now)
        # Turn intervals (Δs = 0): position fixed, heading from the spin profile.
        spin = ds <= 0.0
        if np.any(spin):
            turn_of_interval = np.cumsum(np.diff(self.s) <= 0.0) - 1
            turns = self.turns
            for j in np.unique(turn_of_interval[k[spin]]):
                m = spin & (turn_of_interval[k] == j)
                turn = turns[int(j)]
                ang = turn.start_heading_rad + turn_angle_at(tau[m], turn.sweep_rad, self.robot)
                pose[m, 0], pose[m, 1] = turn.at
                pose[m, 2] = np.arctan2(np.sin(ang), np.cos(ang))
        return np.column_stack((tt, pose, v_now))

    def sample(self, dt_s: float = 0.05) -> FloatArray:
        """Samples (N, 5) [t, x, y, heading, v] at most ``dt_s`` apart, from t = 0 to the end."""
        total = self.travel_time_s
        n = max(1, math.ceil(total / dt_s - 1e-9))
        times = np.linspace(0.0, total, n + 1)
        out = self.state_at_t(times)
        out[0, 4] = 0.0
        out[-1, 4] = 0.0
        return out


def _leg_grid(
    leg: list[DriveSegment], s0: float, robot: Robot, field_: ClearanceField, grid_step_m: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Grid one driving leg every ≤ ``grid_step_m``: (s, limit curve, clearance) at the samples."""
    s_list: list[FloatArray] = []
    p_list: list[FloatArray] = []
    c_list: list[FloatArray] = []
    offset = s0
    for g in leg:
        n = max(1, math.ceil(g.length_m / grid_step_m))
        local = np.linspace(0.0, g.length_m, n + 1)
        lim = arc_speed_limit(g.radius_m, robot) if isinstance(g, ArcSegment) else math.inf
        curv = np.full(n + 1, lim)
        if s_list:  # the junction sample is shared; it takes the lower limit of its two sides
            c_list[-1][-1] = min(c_list[-1][-1], lim)
            local, curv = local[1:], curv[1:]
        s_list.append(offset + local)
        p_list.append(g.point_at(local))
        c_list.append(curv)
        offset += g.length_m
    s = np.concatenate(s_list)
    clearance = np.asarray(field_.clearance(np.concatenate(p_list)), dtype=float)
    # Lower bound of the clearance over each interval (clearance is 1-Lipschitz): (c_i + c_{i+1} − Δs)/2.
    c_int = 0.5 * (clearance[:-1] + clearance[1:] - np.diff(s)) - CLEARANCE_SLACK_M
    c_node = np.minimum(np.concatenate((c_int[:1], c_int)), np.concatenate((c_int, c_int[-1:])))
    v_lim = np.minimum(stoppable_speed(c_node, robot.decel_mps2, robot.reaction_time_s), robot.max_speed_mps)
    return s, np.minimum(v_lim, np.concatenate(c_list)), clearance


def _make_trajectory(
    segments: list[Segment], robot: Robot, field_: ClearanceField, grid_step_m: float = GRID_STEP_M
) -> Trajectory:
    """Profile every driving leg (rest to rest) and put legs and turns in place on one time line."""
    drive = [g for g in segments if not isinstance(g, TurnInPlace)]
    if not drive:
        raise PlanningError("the route has no length: start and goal coincide")
    # Items in order: a turn, or a leg (maximal run of drive segments).
    items: list[TurnInPlace | list[DriveSegment]] = []
    for g in segments:
        if isinstance(g, TurnInPlace):
            items.append(g)
        elif items and isinstance(items[-1], list):
            items[-1].append(g)
        else:
            items.append([g])
    s_parts: list[FloatArray] = [np.zeros(1)]
    v_parts: list[FloatArray] = [np.zeros(1)]
    t_parts: list[FloatArray] = [np.zeros(1)]
    lim_parts: list[FloatArray] = []
    c_parts: list[FloatArray] = []
    s_now, t_now = 0.0, 0.0
    first_lim = first_c = None
    for item in items:
        if isinstance(item, TurnInPlace):
            t_now += turn_duration_s(item.sweep_rad, robot)
            s_parts.append(np.array([s_now]))
            v_parts.append(np.zeros(1))
            t_parts.append(np.array([t_now]))
            lim_parts.append(np.zeros(1))
            c_parts.append(np.asarray(field_.clearance(np.array([item.at])), dtype=float))
            continue
        s_leg, lim_leg, c_leg = _leg_grid(item, s_now, robot, field_, grid_step_m)
        v_leg = max_velocity_profile(s_leg, lim_leg, robot.accel_mps2, robot.decel_mps2)
        t_leg = t_now + profile_times(s_leg, v_leg)
        if first_lim is None:
            first_lim, first_c = lim_leg[:1], c_leg[:1]
        s_parts.append(s_leg[1:])
        v_parts.append(v_leg[1:])
        t_parts.append(t_leg[1:])
        lim_parts.append(lim_leg[1:])
        c_parts.append(c_leg[1:])
        s_now, t_now = float(s_leg[-1]), float(t_leg[-1])
    assert first_lim is not None and first_c is not None
    if isinstance(items[0], TurnInPlace):  # the t = 0 sample sits where the first turn happens
        first_lim, first_c = np.zeros(1), c_parts[0]
    lengths = np.array([g.length_m for g in drive])
    return Trajectory(
        segments=tuple(segments),
        s=np.concatenate(s_parts),
        v=np.concatenate(v_parts),
        t=np.concatenate(t_parts),
        v_limit=np.concatenate([first_lim, *lim_parts]),
        clearance=np.concatenate([first_c, *c_parts]),
        robot=robot,
        _seg_start_s=np.concatenate(([0.0], np.cumsum(lengths)[:-1])),
    )


# ----------------------------------------------------------------------------- route → geometry

#: A chord or arc counts as free when its sampled clearance stays above this (m).
_MIN_FREE_M = 1e-4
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
    n = len(pts)
    if n <= 2:
        return pts
    c = np.asarray(field_.clearance(pts), dtype=float)
    seg_len = np.hypot(*np.diff(pts, axis=0).T)
    seg_floor = 0.5 * (c[:-1] + c[1:] - seg_len)  # lower bound of the clearance on each polyline piece
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = pts[i], pts[j]
        ab = b - a
        norm = math.hypot(ab[0], ab[1])
        mid = pts[i + 1 : j]
        if norm < 1e-12:
            d = np.hypot(*(mid - a).T)
        else:
            d = np.abs(ab[0] * (mid[:, 1] - a[1]) - ab[1] * (mid[:, 0] - a[0])) / norm
        k = i + 1 + int(np.argmax(d))
        d_max = float(np.max(d))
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


def _unit(v: FloatArray) -> FloatArray:
    return v / math.hypot(v[0], v[1])


def _turn(prev: FloatArray, p: FloatArray, nxt: FloatArray) -> tuple[float, float]:
    """(unsigned turning angle, sign: +1 left/CCW, −1 right) at vertex ``p``."""
    u1, u2 = _unit(p - prev), _unit(nxt - p)
    cross = u1[0] * u2[1] - u1[1] * u2[0]
    dot = u1[0] * u2[0] + u1[1] * u2[1]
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
    theta, sign = _turn(prev, p, nxt)
    r = c.radius[k]
    u1, u2 = _unit(p - prev), _unit(nxt - p)
    t_len = r * math.tan(theta / 2.0)
    a, b = p - t_len * u1, p + t_len * u2
    center = a + sign * r * np.array([-u1[1], u1[0]])
    start_angle = math.atan2(a[1] - center[1], a[0] - center[0])
    arc = ArcSegment((float(center[0]), float(center[1])), r, start_angle, sign * theta)
    return arc, a, b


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
    for _ in range(2 * len(pts) + 2):
        _fit_corners(c, min_radius_m, field_)
        corners = [k for k in range(1, len(c.pts) - 1) if not c.stop[k]]
        if not corners:
            break
        # Probe every arc in one query; an arc is free if the interval bound (c_i + c_{i+1} − Δ)/2 is.
        probes = []
        for k in corners:
            arc, _, _ = _arc_at(c, k)
            n = max(2, math.ceil(arc.length_m / _PROBE_STEP_M) + 1)
            probes.append((arc.point_at(np.linspace(0.0, arc.length_m, n)), arc.length_m / (n - 1)))
        clear = np.asarray(field_.clearance(np.concatenate([p for p, _ in probes])), dtype=float)
        redo = False
        offset = 0
        for k, (p, step) in zip(corners, probes, strict=True):
            ck = clear[offset : offset + len(p)]
            offset += len(p)
            if float(np.min(0.5 * (ck[:-1] + ck[1:] - step))) <= _MIN_FREE_M:
                if c.radius[k] > min_radius_m:
                    c.radius[k] = min_radius_m
                else:
                    c.stop[k] = True
                redo = True
        if not redo:
            break
    return _segments_from_corners(c)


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


def _end_heading(seg: Segment) -> float:
    if isinstance(seg, TurnInPlace):
        return seg.end_heading_rad
    return float(seg.heading_at(seg.length_m)[0])


def _start_heading(seg: Segment) -> float:
    if isinstance(seg, TurnInPlace):
        return seg.start_heading_rad
    return float(seg.heading_at(0.0)[0])


def _corner_speeds(pts: FloatArray, robot: Robot, field_: ClearanceField) -> FloatArray:
    """Speed at each vertex of the maximal profile on the raw polyline (for choosing r_min(v))."""
    lines = [LineSegment(tuple(pts[i]), tuple(pts[i + 1])) for i in range(len(pts) - 1)]
    s, lim, _ = _leg_grid(lines, 0.0, robot, field_, 2.0 * GRID_STEP_M)  # type: ignore[arg-type]
    v = max_velocity_profile(s, np.maximum(lim, 0.0), robot.accel_mps2, robot.decel_mps2)
    vertex_s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
    return np.interp(vertex_s, s, v)


def fillet_min_radius(robot: Robot) -> float:
    """Smallest corner arc radius: min_turn_radius, but at least half the wheel base.

    The schema allows min_turn_radius = 0 (r_min(v) then only comes from max_lateral_accel); an arc
    tighter than half the wheel base would need the inner wheel to run backwards, so corners are
    never rounded tighter than that. A larger radius still satisfies curvature ≤ 1/r_min(v).
    """
    return max(robot.min_turn_radius_m, wheel_base_m(robot) / 2.0)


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
        sweep = wrap_angle(_start_heading(segs[0]) - start_heading_rad)
        if abs(sweep) > 1e-6:
            segs.insert(
                0, TurnInPlace((float(pts[0][0]), float(pts[0][1])), wrap_angle(start_heading_rad), sweep)
            )
    if goal_heading_rad is not None:
        h_end = _end_heading(segs[-1])
        sweep = wrap_angle(goal_heading_rad - h_end)
        if abs(sweep) > 1e-6:
            segs.append(TurnInPlace((float(pts[-1][0]), float(pts[-1][1])), h_end, sweep))
    return segs


def build_trajectory(
    polyline: ArrayLike,
    workspace: ClearanceField,
    robot: Robot,
    start_heading_rad: float | None = None,
    goal_heading_rad: float | None = None,
    grid_step_m: float = GRID_STEP_M,
) -> Trajectory:
    """The route ``polyline`` (start … goal) as lines + arcs + turns with its maximal profile.

    A Workspace is wrapped in a PathClearance (same values, chunked queries) unless already wrapped.
    """
    field_ = _fast_field(workspace)
    segs = build_geometry(polyline, field_, robot, start_heading_rad, goal_heading_rad)
    return _make_trajectory(segs, robot, field_, grid_step_m)


def _fast_field(workspace: ClearanceField) -> ClearanceField:
    """A PathClearance over a Workspace; any other clearance field as it is."""
    from create_vc.planner.workspace import Workspace

    return PathClearance(workspace) if isinstance(workspace, Workspace) else workspace


def trajectory_from_segments(
    segments: list[Segment], workspace: ClearanceField, robot: Robot, grid_step_m: float = GRID_STEP_M
) -> Trajectory:
    """Profile a given geometry (e.g. loaded from a plan file) with the same rules as the planner."""
    return _make_trajectory(list(segments), robot, _fast_field(workspace), grid_step_m)


def estimate_travel_time(
    polyline: ArrayLike,
    workspace: ClearanceField,
    robot: Robot,
    clearance: ArrayLike | None = None,
    max_step_m: float = 0.1,
) -> float:
    """A cheap travel-time estimate: the maximal profile on the raw polyline (no arcs, no turns).

    Uses the route's own clearance at its vertices when given (no geometry query); chords longer than
    ``max_step_m`` are subdivided with linearly interpolated clearance. inf if the route touches.
    """
    pts = np.asarray(polyline, dtype=float).reshape(-1, 2)
    if clearance is None:
        c = np.asarray(workspace.clearance(pts), dtype=float)
    else:
        c = np.asarray(clearance, dtype=float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate(([True], seg > 1e-12))
    pts, c = pts[keep], c[keep]
    if len(pts) < 2:
        return math.inf
    s_v = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
    n_sub = np.maximum(1, np.ceil(np.diff(s_v) / max_step_m).astype(int))
    if np.any(n_sub > 1):
        frac = np.concatenate([np.arange(k) / k for k in n_sub])
        base = np.repeat(np.arange(len(n_sub)), n_sub)
        s = np.concatenate((s_v[base] + frac * np.diff(s_v)[base], s_v[-1:]))
        c = np.concatenate((c[base] + frac * np.diff(c)[base], c[-1:]))
    else:
        s = s_v
    c_int = 0.5 * (c[:-1] + c[1:] - np.diff(s))
    c_node = np.minimum(np.concatenate((c_int[:1], c_int)), np.concatenate((c_int, c_int[-1:])))
    lim = np.minimum(stoppable_speed(c_node, robot.decel_mps2, robot.reaction_time_s), robot.max_speed_mps)
    if s.size > 2 and float(np.min(lim[1:-1])) <= 0.0:
        return math.inf
    v = max_velocity_profile(s, lim, robot.accel_mps2, robot.decel_mps2)
    return float(profile_times(s, v)[-1])


# --------------------------------------------------------------------------------- certification


@dataclass(frozen=True)
class Certificate:
    """The result of re-checking a trajectory against the real clearance and the robot's limits."""

    ok: bool
    min_braking_margin: float
    min_braking_margin_at: Vec
    min_braking_margin_bound: float
    max_accel: float
    max_decel: float
    max_curvature_ratio: float
    max_speed: float
    max_heading_jump: float
    max_sample_gap_s: float
    samples_checked: int
    violations: tuple[str, ...] = ()
    max_wheel_speed: float = 0.0  # m/s, the fastest wheel anywhere (outer wheel on arcs, spins)

    def to_dict(self) -> dict[str, object]:
        return {
            "ok": self.ok,
            "min_braking_margin": self.min_braking_margin,
            "min_braking_margin_at": list(self.min_braking_margin_at),
            "min_braking_margin_bound": self.min_braking_margin_bound,
            "max_accel": self.max_accel,
            "max_decel": self.max_decel,
            "max_curvature_ratio": self.max_curvature_ratio,
            "max_speed": self.max_speed,
            "max_wheel_speed": self.max_wheel_speed,
            "max_heading_jump": self.max_heading_jump,
            "max_sample_gap_s": self.max_sample_gap_s,
            "samples_checked": self.samples_checked,
            "violations": list(self.violations),
        }


#: Numeric slack of the certificate: braking margin (m), relative acceleration, curvature ratio.
MARGIN_TOL_M = 1e-9
ACCEL_REL_TOL = 1e-6
CURVATURE_TOL = 1e-6


def r_min(speed_mps: ArrayLike, robot: Robot) -> FloatArray:
    """Minimum turning radius at speed v: max(min_turn_radius, v²/max_lateral_accel)."""
    v = np.asarray(speed_mps, dtype=float)
    r = np.full(v.shape, robot.min_turn_radius_m)
    if robot.max_lateral_accel_mps2 is not None:
        r = np.maximum(r, v * v / robot.max_lateral_accel_mps2)
    return r


#: Points of every certificate re-measured with the reference clearance (the workspace's own query).
REFERENCE_CHECKS = 256


def certify(
    trajectory: Trajectory,
    workspace: ClearanceField,
    robot: Robot,
    dt_s: float = 0.05,
    fast: ClearanceField | None = None,
) -> Certificate:
    """Check c(q) ≥ d(v), |a| within limits, curvature ≤ 1/r_min(v) and every wheel ≤ 0.5 m/s.

    Braking is checked at every profile grid point (≤ 1 cm apart) and at the timed samples every
    ``dt_s`` (by default the plan file's 0.05 s samples, what the executive follows); between grid
    points the clearance bound (c_i + c_{i+1} − Δs)/2 ≥ max d(v) covers every point of the interval.
    The bulk of the clearances comes from ``fast`` (a PathClearance over the workspace, built here if
    not given); the worst points and a spread of others are re-measured with ``workspace.clearance``
    itself, and any disagreement fails the certificate.
    """
    tr = trajectory
    violations: list[str] = []
    ds = np.diff(tr.s)
    drive = ds > 0.0
    s_mid = 0.5 * (tr.s[:-1] + tr.s[1:])[drive]
    timed = tr.state_at_t(np.arange(0.0, tr.travel_time_s + dt_s, dt_s))
    # Points at rest during turns sit at the turn's s: pose_at_s gives the same place.
    pos_grid = tr.pose_at_s(tr.s)[:, :2]
    pts = np.vstack((pos_grid, timed[:, 1:3]))
    speeds = np.concatenate((tr.v, timed[:, 4]))
    engine = fast if fast is not None else _fast_field(workspace)
    clearance = np.asarray(engine.clearance(pts), dtype=float)
    if engine is not workspace:
        d_all = braking_distance(speeds, robot.decel_mps2, robot.reaction_time_s)
        worst_few = np.argsort(clearance - d_all)[: REFERENCE_CHECKS // 2]
        spread = np.linspace(0, len(pts) - 1, REFERENCE_CHECKS // 2).astype(int)
        check = np.unique(np.concatenate((worst_few, spread)))
        reference = np.asarray(workspace.clearance(pts[check]), dtype=float)
        gap = float(np.max(np.abs(reference - clearance[check])))
        if gap > 1e-9:
            violations.append(f"the fast and the reference clearance disagree by {gap:.2e} m")
        clearance[check] = np.minimum(clearance[check], reference)
    margin = clearance - braking_distance(speeds, robot.decel_mps2, robot.reaction_time_s)
    worst = int(np.argmin(margin))
    min_margin = float(margin[worst])
    worst_at = (float(pts[worst, 0]), float(pts[worst, 1]))
    if min_margin < -MARGIN_TOL_M:
        violations.append(
            f"braking margin {min_margin:.4f} m at ({worst_at[0]:.3f}, {worst_at[1]:.3f}): clearance "
            f"{clearance[worst]:.4f} m < braking distance from {speeds[worst]:.3f} m/s"
        )
    # Interval bound: (c_i + c_{i+1} − Δs)/2 ≥ max d over the interval (holds between all samples).
    c_grid = clearance[: tr.s.size]
    d_grid = braking_distance(tr.v, robot.decel_mps2, robot.reaction_time_s)
    bound = 0.5 * (c_grid[:-1] + c_grid[1:] - ds) - np.maximum(d_grid[:-1], d_grid[1:])
    min_bound = float(np.min(bound[drive])) if np.any(drive) else math.inf
    if min_bound < -MARGIN_TOL_M:
        k = int(np.argmin(np.where(drive, bound, np.inf)))
        violations.append(
            f"braking margin bound {min_bound:.4f} m between s = {tr.s[k]:.3f} and {tr.s[k + 1]:.3f} m"
        )
    # Accelerations on driving intervals.
    a_int = np.zeros(ds.size)
    a_int[drive] = (tr.v[1:][drive] ** 2 - tr.v[:-1][drive] ** 2) / (2.0 * ds[drive])
    max_acc = float(max(0.0, np.max(a_int)))
    max_dec = float(max(0.0, -np.min(a_int)))
    if max_acc > robot.accel_mps2 * (1.0 + ACCEL_REL_TOL):
        k = int(np.argmax(a_int))
        violations.append(f"acceleration {max_acc:.4f} m/s² > {robot.accel_mps2} at s = {tr.s[k]:.3f} m")
    if max_dec > robot.decel_mps2 * (1.0 + ACCEL_REL_TOL):
        k = int(np.argmin(a_int))
        violations.append(f"deceleration {max_dec:.4f} m/s² > {robot.decel_mps2} at s = {tr.s[k]:.3f} m")
    # Curvature against r_min(v) and the outer wheel's speed v·(1 + b/(2R)), per arc (junction samples
    # checked on both sides). Speed is monotone between grid samples, so the samples bound it.
    ratio = 0.0
    ratio_at = 0.0
    wheel = float(np.max(tr.v))  # on lines both wheels run at v
    wheel_at = float(tr.s[int(np.argmax(tr.v))])
    s0 = 0.0
    for seg in tr.drive_segments:
        if isinstance(seg, ArcSegment):
            s1 = s0 + seg.length_m
            local = np.concatenate(
                (tr.s[(tr.s >= s0) & (tr.s <= s1)], s_mid[(s_mid >= s0) & (s_mid <= s1)], [s0, s1])
            )
            v_loc = tr.speed_at_s(local)
            rr = r_min(v_loc, robot) / seg.radius_m
            k = int(np.argmax(rr))
            if rr[k] > ratio:
                ratio, ratio_at = float(rr[k]), float(local[k])
            w = v_loc * float(outer_wheel_factor(seg.radius_m, robot))
            k = int(np.argmax(w))
            if w[k] > wheel:
                wheel, wheel_at = float(w[k]), float(local[k])
        s0 += seg.length_m
    if ratio > 1.0 + CURVATURE_TOL:
        violations.append(f"turn radius below r_min(v) by a factor {ratio:.4f} at s = {ratio_at:.3f} m")
    half_base = wheel_base_m(robot) / 2.0
    for turn in tr.turns:  # a spin runs both wheels at ±ω·b/2
        omega, alpha = spin_limits(robot)
        wheel = max(wheel, min(omega, math.sqrt(abs(turn.sweep_rad) * alpha)) * half_base)
    if wheel > MAX_WHEEL_SPEED_MPS * (1.0 + 1e-9):
        violations.append(
            f"outer wheel speed {wheel:.4f} m/s above the firmware's {MAX_WHEEL_SPEED_MPS} m/s "
            f"at s = {wheel_at:.3f} m"
        )
    # Speed cap, rest at both ends and during turns, heading continuity.
    v_max = float(np.max(tr.v))
    if v_max > robot.max_speed_mps * (1.0 + 1e-9):
        violations.append(f"speed {v_max:.4f} m/s above max_speed {robot.max_speed_mps}")
    if tr.v[0] != 0.0 or tr.v[-1] != 0.0:
        violations.append("the trajectory does not start and end at rest")
    if np.any(~drive & ((tr.v[:-1] != 0.0) | (tr.v[1:] != 0.0))):
        violations.append("a turn in place is not at rest")
    jump = _max_heading_jump(tr.segments)
    if jump > JOIN_TOL:
        violations.append(f"heading jumps by {jump:.4f} rad between segments (no turn in place there)")
    samples = tr.sample()
    gap = float(np.max(np.diff(samples[:, 0]))) if len(samples) > 1 else 0.0
    return Certificate(
        ok=not violations,
        min_braking_margin=min_margin,
        min_braking_margin_at=worst_at,
        min_braking_margin_bound=min_bound,
        max_accel=max_acc,
        max_decel=max_dec,
        max_curvature_ratio=ratio,
        max_speed=v_max,
        max_heading_jump=jump,
        max_sample_gap_s=gap,
        samples_checked=int(pts.shape[0]),
        violations=tuple(violations),
        max_wheel_speed=wheel,
    )


def _max_heading_jump(segments: tuple[Segment, ...]) -> float:
    """Largest heading discontinuity between consecutive segments, positions included (m or rad)."""
    worst = 0.0
    for a, b in zip(segments[:-1], segments[1:], strict=True):
        worst = max(worst, abs(wrap_angle(_start_heading(b) - _end_heading(a))))
        pa = a.point_at(a.length_m)[0]
        pb = b.point_at(0.0)[0]
        worst = max(worst, float(math.hypot(*(pb - pa))))
    return worst


def require_certified(certificate: Certificate, what: str) -> None:
    """Raise PlanningError naming the worst violation if the certificate failed."""
    if not certificate.ok:
        raise PlanningError(f"{what} fails certification: {certificate.violations[0]}")
