"""Trajectories: the final geometry (lines, corner arcs, turns in place) with its maximal v(s) profile.

How a route polyline becomes a trajectory (``build_trajectory``):

1. Smoothing (create_vc.planner.smoothing): simplify the polyline, fillet its corners with arcs of at
   least r_min(v) (or stop and turn in place), add the turns at start and goal.
2. Profile: the geometry is sampled every ≤ 1 cm; the limit curve (create_vc.planner.limits.leg_grid) is
   min(v_lim, max_speed, √(a_lat·R) on arcs, outer wheel within the firmware's limit on arcs), so any
   radius ≥ min_turn_radius is consistent with r_min(v) and no profile/radius iteration is needed. Each
   leg between rests is profiled by ``max_velocity_profile`` with v = 0 at both ends.
3. Timing: legs and turns in place (trapezoidal spins, create_vc.planner.limits) on one time line;
   ``Trajectory.state_at_t`` and ``sample`` give the timed states the plan file stores.

Certification lives in create_vc.planner.certify. The segment classes (create_vc.geometry), the limits,
the smoothing and the certificate are re-exported here, where tests and tools have always imported them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from create_vc.errors import PlanningError
from create_vc.geometry import (
    ArcSegment,
    DriveSegment,
    LineSegment,
    Segment,
    TurnInPlace,
    Vec,
    wrap_angle,
    wrap_angles,
)
from create_vc.mission import Robot
from create_vc.planner.field import ClearanceField, fast_field
from create_vc.planner.limits import (
    CLEARANCE_SLACK_M,
    GRID_STEP_M,
    SPIN_WHEEL_SPEED_MPS,
    WHEEL_BASE_M,
    arc_speed_limit,
    fillet_min_radius,
    leg_grid,
    node_margin_s,
    outer_wheel_factor,
    r_min,
    spin_limits,
    turn_angle_at,
    turn_duration_s,
    wheel_base_m,
)
from create_vc.planner.profile import max_velocity_profile, profile_times
from create_vc.planner.smoothing import (
    SIMPLIFY_TOLERANCE_M,
    build_geometry,
    dedupe_polyline,
    fillet_route,
    simplify_polyline,
)
from create_vc.safety import SafetyModel, resolve_safety
from firmware_protocol.robot_spec import MAX_WHEEL_SPEED_MPS

FloatArray = NDArray[np.float64]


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
        return np.column_stack((x, y, wrap_angles(h)))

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
                pose[m, 2] = wrap_angles(ang)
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


def _make_trajectory(
    segments: list[Segment],
    robot: Robot,
    field_: ClearanceField,
    grid_step_m: float = GRID_STEP_M,
    safety: SafetyModel | None = None,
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
        s_leg, lim_leg, c_leg = leg_grid(item, s_now, robot, field_, grid_step_m, safety)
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


def build_trajectory(
    polyline: ArrayLike,
    workspace: ClearanceField,
    robot: Robot,
    start_heading_rad: float | None = None,
    goal_heading_rad: float | None = None,
    grid_step_m: float = GRID_STEP_M,
    safety: SafetyModel | None = None,
) -> Trajectory:
    """The route ``polyline`` (start … goal) as lines + arcs + turns with its maximal profile.

    A Workspace is wrapped in a PathClearance (same values, chunked queries) unless already wrapped.
    The limit curve is d⁻¹(c − m(s)) of ``safety`` (default: the paper's model of ``robot``).
    """
    field_ = fast_field(workspace)
    segs = build_geometry(polyline, field_, robot, start_heading_rad, goal_heading_rad)
    return _make_trajectory(segs, robot, field_, grid_step_m, safety)


def trajectory_from_segments(
    segments: list[Segment],
    workspace: ClearanceField,
    robot: Robot,
    grid_step_m: float = GRID_STEP_M,
    safety: SafetyModel | None = None,
) -> Trajectory:
    """Profile a given geometry (e.g. loaded from a plan file) with the same rules as the planner."""
    return _make_trajectory(list(segments), robot, fast_field(workspace), grid_step_m, safety)


def estimate_travel_time(
    polyline: ArrayLike,
    workspace: ClearanceField,
    robot: Robot,
    clearance: ArrayLike | None = None,
    max_step_m: float = 0.1,
    safety: SafetyModel | None = None,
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
    model = resolve_safety(robot, safety)
    lim = np.minimum(model.speed_limit(c_node, node_margin_s(s)), robot.max_speed_mps)
    if s.size > 2 and float(np.min(lim[1:-1])) <= 0.0:
        return math.inf
    v = max_velocity_profile(s, lim, robot.accel_mps2, robot.decel_mps2)
    if np.any(v[:-1] + v[1:] <= 0.0):
        # A limit so close to 0 (e.g. a vertex 1 cm from a wall on a 2 cm grid) that v² is lost in the
        # rounding of the profile's passes: the route cannot be driven, like a limit of 0 above.
        return math.inf
    return float(profile_times(s, v)[-1])


# Re-exports: the certificate (imported last: certify's module only names Trajectory for type hints).
from create_vc.planner.certify import (  # noqa: E402
    ACCEL_REL_TOL,
    CURVATURE_TOL,
    JOIN_TOL,
    MARGIN_TOL_M,
    REFERENCE_CHECKS,
    Certificate,
    certify,
    require_certified,
)

__all__ = [
    "ACCEL_REL_TOL",
    "CLEARANCE_SLACK_M",
    "CURVATURE_TOL",
    "GRID_STEP_M",
    "JOIN_TOL",
    "MARGIN_TOL_M",
    "MAX_WHEEL_SPEED_MPS",
    "REFERENCE_CHECKS",
    "SIMPLIFY_TOLERANCE_M",
    "SPIN_WHEEL_SPEED_MPS",
    "WHEEL_BASE_M",
    "ArcSegment",
    "Certificate",
    "ClearanceField",
    "DriveSegment",
    "LineSegment",
    "Segment",
    "Trajectory",
    "TurnInPlace",
    "Vec",
    "arc_speed_limit",
    "build_geometry",
    "build_trajectory",
    "certify",
    "dedupe_polyline",
    "estimate_travel_time",
    "fillet_min_radius",
    "fillet_route",
    "outer_wheel_factor",
    "r_min",
    "require_certified",
    "simplify_polyline",
    "spin_limits",
    "trajectory_from_segments",
    "turn_angle_at",
    "turn_duration_s",
    "wheel_base_m",
    "wrap_angle",
]
