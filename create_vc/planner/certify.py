"""Certification: re-check a finished trajectory against the real clearance and the robot's limits.

One small function per check, each returning what it measured and what it found wrong; ``certify`` runs
them all and gathers the results in a ``Certificate``. The checks:

- braking, under the plan's SafetyModel (create_vc.safety): c(q) − m(s) ≥ d(v), d including reaction
  time, command latency and speed reserve and m(s) the localization margin after s driven, at every
  profile grid point (≤ 1 cm apart) and at the timed samples, and the interval bound
  (c_i + c_{i+1} − Δs)/2 − m(s_{i+1}) ≥ max d(v) between grid points, so the constraint holds at every
  point of the path (clearance is 1-Lipschitz, m grows with s);
- acceleration and deceleration on every driving interval within accel / decel;
- curvature within 1/r_min(v) on arcs; every wheel within the firmware's limit (outer wheel on arcs,
  both wheels in spins); speed within max_speed;
- rest at start, goal and during turns in place; no heading or position jump between segments; timed
  samples at most ``dt_s`` apart.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from create_vc.errors import PlanningError
from create_vc.geometry import ArcSegment, Segment, Vec, end_heading, start_heading, wrap_angle
from create_vc.mission import Robot
from create_vc.planner.field import ClearanceField, fast_field
from create_vc.planner.limits import max_wheel_speed_mps, r_min, spin_peak_wheel_speed_mps, wheel_base_m
from create_vc.safety import SafetyModel, resolve_safety
from firmware_protocol import kinematics

if TYPE_CHECKING:  # the trajectory module re-exports this one, so no run-time import back
    from create_vc.planner.trajectory import Trajectory

FloatArray = NDArray[np.float64]

#: Numeric slack of the certificate: braking margin (m), relative acceleration, curvature ratio.
MARGIN_TOL_M = 1e-9
ACCEL_REL_TOL = 1e-6
CURVATURE_TOL = 1e-6
#: Segments must join within this (m, or rad for the heading) to count as continuous.
JOIN_TOL = 1e-5
#: Points of every certificate re-measured with the reference clearance (the workspace's own query).
REFERENCE_CHECKS = 256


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


@dataclass(frozen=True)
class Check:
    """What one check measured (its worst value, and where along s when that is known) and its findings."""

    value: float
    at_s: float = math.nan
    violations: tuple[str, ...] = ()


def _found(message: str | None) -> tuple[str, ...]:
    return () if message is None else (message,)


# ----------------------------------------------------------------------------------- clearance


def braking_points(tr: Trajectory, dt_s: float) -> tuple[FloatArray, FloatArray]:
    """The points (N, 2) and speeds (N,) braking is checked at: every grid point, then the timed samples.

    Points at rest during turns sit at the turn's s, so pose_at_s gives the same place.
    """
    pts, speeds, _ = braking_states(tr, dt_s)
    return pts, speeds


def driven_at_t(tr: Trajectory, times: FloatArray) -> FloatArray:
    """Distance driven s at ``times``: s(t) interpolated on the profile grid (v is monotone between grid
    points, so the linear interpolation lies within the interval and m(s) is bounded by its end)."""
    return np.interp(times, tr.t, tr.s)


def braking_states(tr: Trajectory, dt_s: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(points (N, 2), speeds (N,), distance driven (N,)) braking is checked at, as ``braking_points``."""
    times = np.arange(0.0, tr.travel_time_s + dt_s, dt_s)
    timed = tr.state_at_t(times)
    pts = np.vstack((tr.pose_at_s(tr.s)[:, :2], timed[:, 1:3]))
    driven = np.concatenate((tr.s, driven_at_t(tr, np.minimum(times, tr.travel_time_s))))
    return pts, np.concatenate((tr.v, timed[:, 4])), driven


def measured_clearance(
    pts: FloatArray,
    speeds: FloatArray,
    workspace: ClearanceField,
    fast: ClearanceField | None,
    robot: Robot,
    safety: SafetyModel | None = None,
    driven: FloatArray | None = None,
) -> tuple[FloatArray, Check]:
    """Clearance at ``pts`` from the fast field, the worst and a spread of points re-measured exactly.

    The check's value is the largest disagreement between the fast and the reference clearance; any
    disagreement above 1e-9 m is a violation, and the lower of the two values is kept.
    """
    engine = fast if fast is not None else fast_field(workspace)
    clearance = np.asarray(engine.clearance(pts), dtype=float)
    if engine is workspace:
        return clearance, Check(0.0)
    model = resolve_safety(robot, safety)
    margin = model.braking_margin(clearance, np.zeros_like(speeds) if driven is None else driven, speeds)
    worst_few = np.argsort(margin)[: REFERENCE_CHECKS // 2]
    spread = np.linspace(0, len(pts) - 1, REFERENCE_CHECKS // 2).astype(int)
    check = sorted_unique(np.concatenate((worst_few, spread)))
    reference = np.asarray(workspace.clearance(pts[check]), dtype=float)
    gap = float(np.max(np.abs(reference - clearance[check])))
    clearance[check] = np.minimum(clearance[check], reference)
    message = f"the fast and the reference clearance disagree by {gap:.2e} m" if gap > 1e-9 else None
    return clearance, Check(gap, violations=_found(message))


def sorted_unique(values: NDArray[np.intp]) -> NDArray[np.intp]:
    """The distinct values, ascending: 1-D ``np.unique(values)``'s array, by a sort and a comparison of
    neighbours, because numpy 2's ``np.unique`` imports numpy.ma (about 10 ms of every ``create-vc
    plan``, issue 17)."""
    ordered = np.sort(values)
    if ordered.size < 2:
        return ordered
    return ordered[np.concatenate(([True], ordered[1:] != ordered[:-1]))]


def check_braking(
    pts: FloatArray,
    speeds: FloatArray,
    clearance: FloatArray,
    robot: Robot,
    safety: SafetyModel | None = None,
    driven: FloatArray | None = None,
) -> tuple[Check, Vec]:
    """c − m(s) − d(v) at every checked point; (its minimum, where it is). s = 0 where ``driven`` is None."""
    model = resolve_safety(robot, safety)
    margin = model.braking_margin(clearance, np.zeros_like(speeds) if driven is None else driven, speeds)
    worst = int(np.argmin(margin))
    min_margin = float(margin[worst])
    at = (float(pts[worst, 0]), float(pts[worst, 1]))
    message = None
    if min_margin < -MARGIN_TOL_M:
        message = (
            f"braking margin {min_margin:.4f} m at ({at[0]:.3f}, {at[1]:.3f}): clearance "
            f"{clearance[worst]:.4f} m less the localization margin < braking distance from "
            f"{speeds[worst]:.3f} m/s"
        )
    return Check(min_margin, violations=_found(message)), at


def check_braking_between_samples(
    tr: Trajectory, grid_clearance: FloatArray, robot: Robot, safety: SafetyModel | None = None
) -> Check:
    """Interval bound (c_i + c_{i+1} − Δs)/2 − m(s_{i+1}) − max d over each driving interval (covers every
    point: clearance is 1-Lipschitz, m grows with s, v is monotone between grid points)."""
    model = resolve_safety(robot, safety)
    ds = np.diff(tr.s)
    drive = ds > 0.0
    d_grid = model.braking_distance(tr.v)
    c_low = 0.5 * (grid_clearance[:-1] + grid_clearance[1:] - ds) - model.localization_margin(tr.s[1:])
    bound = c_low - np.maximum(d_grid[:-1], d_grid[1:])
    if not np.any(drive):
        return Check(math.inf)
    k = int(np.argmin(np.where(drive, bound, np.inf)))
    min_bound = float(bound[k])
    message = None
    if min_bound < -MARGIN_TOL_M:
        message = f"braking margin bound {min_bound:.4f} m between s = {tr.s[k]:.3f} and {tr.s[k + 1]:.3f} m"
    return Check(min_bound, float(tr.s[k]), _found(message))


# ------------------------------------------------------------------------------ speed and accel


def interval_accels(tr: Trajectory) -> FloatArray:
    """Acceleration (v_{i+1}² − v_i²)/(2Δs) on every driving interval; 0 on turns in place."""
    ds = np.diff(tr.s)
    drive = ds > 0.0
    a_int = np.zeros(ds.size)
    a_int[drive] = (tr.v[1:][drive] ** 2 - tr.v[:-1][drive] ** 2) / (2.0 * ds[drive])
    return a_int


def check_accel(tr: Trajectory, robot: Robot) -> Check:
    """The largest acceleration against the robot's accel limit."""
    a_int = interval_accels(tr)
    k = int(np.argmax(a_int))
    max_acc = float(max(0.0, a_int[k]))
    message = None
    if max_acc > robot.accel_mps2 * (1.0 + ACCEL_REL_TOL):
        message = f"acceleration {max_acc:.4f} m/s² > {robot.accel_mps2} at s = {tr.s[k]:.3f} m"
    return Check(max_acc, float(tr.s[k]), _found(message))


def check_decel(tr: Trajectory, robot: Robot) -> Check:
    """The largest deceleration against the robot's decel limit."""
    a_int = interval_accels(tr)
    k = int(np.argmin(a_int))
    max_dec = float(max(0.0, -a_int[k]))
    message = None
    if max_dec > robot.decel_mps2 * (1.0 + ACCEL_REL_TOL):
        message = f"deceleration {max_dec:.4f} m/s² > {robot.decel_mps2} at s = {tr.s[k]:.3f} m"
    return Check(max_dec, float(tr.s[k]), _found(message))


def check_speed_cap(tr: Trajectory, robot: Robot) -> Check:
    """The top speed against max_speed."""
    v_max = float(np.max(tr.v))
    message = None
    if v_max > robot.max_speed_mps * (1.0 + 1e-9):
        message = f"speed {v_max:.4f} m/s above max_speed {robot.max_speed_mps}"
    return Check(v_max, float(tr.s[int(np.argmax(tr.v))]), _found(message))


def _arc_speeds(tr: Trajectory) -> Iterator[tuple[ArcSegment, FloatArray, FloatArray]]:
    """Per arc: (arc, s values on it, speeds there): grid points, interval midpoints and both ends.

    Speed is monotone between grid samples, so these bound it on the whole arc; junction samples are
    checked on both sides.
    """
    ds = np.diff(tr.s)
    s_mid = 0.5 * (tr.s[:-1] + tr.s[1:])[ds > 0.0]
    s0 = 0.0
    for seg in tr.drive_segments:
        s1 = s0 + seg.length_m
        if isinstance(seg, ArcSegment):
            local = np.concatenate(
                (tr.s[(tr.s >= s0) & (tr.s <= s1)], s_mid[(s_mid >= s0) & (s_mid <= s1)], [s0, s1])
            )
            yield seg, local, tr.speed_at_s(local)
        s0 = s1


#: Per arc: (arc, s values on it, speeds there), as ``_arc_speeds`` yields them.
ArcSpeeds = list[tuple[ArcSegment, FloatArray, FloatArray]]


def check_curvature(tr: Trajectory, robot: Robot, arcs: ArcSpeeds | None = None) -> Check:
    """The largest r_min(v)/R on any arc (≤ 1: the arc is no tighter than the speed allows).

    ``arcs``: ``_arc_speeds(tr)`` if the caller has it already (certify shares it with the wheel check).
    """
    ratio, ratio_at = 0.0, 0.0
    for seg, local, v_loc in _arc_speeds(tr) if arcs is None else arcs:
        rr = r_min(v_loc, robot) / seg.radius_m
        k = int(np.argmax(rr))
        if rr[k] > ratio:
            ratio, ratio_at = float(rr[k]), float(local[k])
    message = None
    if ratio > 1.0 + CURVATURE_TOL:
        message = f"turn radius below r_min(v) by a factor {ratio:.4f} at s = {ratio_at:.3f} m"
    return Check(ratio, ratio_at, _found(message))


def check_wheel_speed(tr: Trajectory, robot: Robot, arcs: ArcSpeeds | None = None) -> Check:
    """The fastest wheel anywhere: v on lines, v·(1 + b/(2R)) on arcs, ω·b/2 in spins.

    ``arcs``: ``_arc_speeds(tr)`` if the caller has it already, as for ``check_curvature``.
    """
    wheel = float(np.max(tr.v))  # on lines both wheels run at v
    wheel_at = float(tr.s[int(np.argmax(tr.v))])
    base = wheel_base_m(robot)
    for seg, local, v_loc in _arc_speeds(tr) if arcs is None else arcs:
        # limits.outer_wheel_factor's own scalar: firmware_protocol.kinematics.outer_wheel_factor
        w = v_loc * kinematics.outer_wheel_factor(float(seg.radius_m), base)
        k = int(np.argmax(w))
        if w[k] > wheel:
            wheel, wheel_at = float(w[k]), float(local[k])
    for turn in tr.turns:  # a spin runs both wheels at ±ω·b/2
        wheel = max(wheel, spin_peak_wheel_speed_mps(turn.sweep_rad, robot))
    limit = max_wheel_speed_mps(robot)
    message = None
    if wheel > limit * (1.0 + 1e-9):
        message = (
            f"outer wheel speed {wheel:.4f} m/s above the firmware's {limit} m/s at s = {wheel_at:.3f} m"
        )
    return Check(wheel, wheel_at, _found(message))


# ---------------------------------------------------------------------------- rest and continuity


def check_rest(tr: Trajectory) -> Check:
    """Rest at the start, at the goal and during every turn in place (value: the fastest such sample)."""
    drive = np.diff(tr.s) > 0.0
    turning = ~drive & ((tr.v[:-1] != 0.0) | (tr.v[1:] != 0.0))
    found: list[str] = []
    if tr.v[0] != 0.0 or tr.v[-1] != 0.0:
        found.append("the trajectory does not start and end at rest")
    if np.any(turning):
        found.append("a turn in place is not at rest")
    spin_v = np.concatenate((tr.v[:-1][turning], tr.v[1:][turning]))
    return Check(float(max(abs(tr.v[0]), abs(tr.v[-1]), *np.abs(spin_v))), violations=tuple(found))


def max_heading_jump(segments: tuple[Segment, ...]) -> float:
    """Largest heading discontinuity between consecutive segments, positions included (m or rad)."""
    worst = 0.0
    for a, b in zip(segments[:-1], segments[1:], strict=True):
        worst = max(worst, abs(wrap_angle(start_heading(b) - end_heading(a))))
        pa = a.point_at(a.length_m)[0]
        pb = b.point_at(0.0)[0]
        worst = max(worst, float(math.hypot(*(pb - pa))))
    return worst


def check_continuity(tr: Trajectory) -> Check:
    """Consecutive segments join in position and heading (a heading change needs a turn in place)."""
    jump = max_heading_jump(tr.segments)
    message = None
    if jump > JOIN_TOL:
        message = f"heading jumps by {jump:.4f} rad between segments (no turn in place there)"
    return Check(jump, violations=_found(message))


def check_sample_spacing(tr: Trajectory, dt_s: float) -> Check:
    """The timed samples the plan file stores (``Trajectory.sample``) are at most ``dt_s`` apart."""
    samples = tr.sample(dt_s)
    gap = float(np.max(np.diff(samples[:, 0]))) if len(samples) > 1 else 0.0
    message = None
    if gap > dt_s * (1.0 + 1e-9):
        message = f"samples {gap:.4f} s apart, more than {dt_s} s"
    return Check(gap, violations=_found(message))


# ---------------------------------------------------------------------------------------- certify


def certify(
    trajectory: Trajectory,
    workspace: ClearanceField,
    robot: Robot,
    dt_s: float = 0.05,
    fast: ClearanceField | None = None,
    safety: SafetyModel | None = None,
) -> Certificate:
    """Check c(q) − m(s) ≥ d(v), |a| within limits, curvature ≤ 1/r_min(v) and every wheel within the limit.

    Braking is judged under ``safety`` (default: the paper's model of ``robot``: c(q) ≥ v²/(2·decel) +
    reaction·v); the plan records the model it was certified under.

    Braking is checked at every profile grid point and at the timed samples every ``dt_s`` (by default
    the plan file's 0.05 s samples, what the executive follows). The bulk of the clearances comes from
    ``fast`` (a PathClearance over the workspace, built here if not given); the worst points and a spread
    of others are re-measured with ``workspace.clearance`` itself, and any disagreement fails.
    """
    tr = trajectory
    pts, speeds, driven = braking_states(tr, dt_s)
    clearance, agreement = measured_clearance(pts, speeds, workspace, fast, robot, safety, driven)
    braking, worst_at = check_braking(pts, speeds, clearance, robot, safety, driven)
    bound = check_braking_between_samples(tr, clearance[: tr.s.size], robot, safety)
    accel, decel = check_accel(tr, robot), check_decel(tr, robot)
    arcs = list(_arc_speeds(tr))
    curvature, wheel = check_curvature(tr, robot, arcs), check_wheel_speed(tr, robot, arcs)
    speed, rest, joins = check_speed_cap(tr, robot), check_rest(tr), check_continuity(tr)
    spacing = check_sample_spacing(tr, dt_s)
    checks = (agreement, braking, bound, accel, decel, curvature, wheel, speed, rest, joins, spacing)
    violations = tuple(v for c in checks for v in c.violations)
    return Certificate(
        ok=not violations,
        min_braking_margin=braking.value,
        min_braking_margin_at=worst_at,
        min_braking_margin_bound=bound.value,
        max_accel=accel.value,
        max_decel=decel.value,
        max_curvature_ratio=curvature.value,
        max_speed=speed.value,
        max_heading_jump=joins.value,
        max_sample_gap_s=spacing.value,
        samples_checked=int(pts.shape[0]),
        violations=violations,
        max_wheel_speed=wheel.value,
    )


def require_certified(certificate: Certificate, what: str) -> None:
    """Raise PlanningError naming the worst violation if the certificate failed."""
    if not certificate.ok:
        raise PlanningError(f"{what} fails certification: {certificate.violations[0]}")
