"""The robot's limits as the planner sees them: wheel-speed caps on arcs, spins, r_min(v), the limit curve.

Every number comes from the mission's Robot or from ``firmware_protocol.robot_spec`` (wheel base, the
firmware's 0.5 m/s per wheel); the outer-wheel rule is ``firmware_protocol.kinematics.outer_wheel_factor``.

The limit curve of a driving leg (``leg_grid``) is min(v_lim, max_speed, √(a_lat·R) on arcs,
0.5/(1 + b/(2R)) on arcs): v_lim = d⁻¹(c − m(s)) of the SafetyModel (create_vc.safety) is the speed that
can still stop within a lower bound of the clearance over each grid interval, (c_i + c_{i+1} − Δs)/2
(clearance is 1-Lipschitz), less the localization margin m(s), so the braking constraint holds between
samples too. The last term keeps the outer wheel, which runs at v·(1 + b/(2R)), within the
firmware's limit, so the executive never has to cap a planned arc speed.

Turns in place follow a trapezoidal angular-rate profile: each wheel accelerates at min(accel, decel)
up to ``SPIN_WHEEL_SPEED_MPS`` (capped by max_speed and the firmware's wheel limit).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from create_vc.geometry import ArcSegment, DriveSegment
from create_vc.mission import Robot
from create_vc.planner.field import ClearanceField, memo_of
from create_vc.safety import SafetyModel, resolve_safety
from firmware_protocol import kinematics
from firmware_protocol.robot_spec import RobotSpec, robot_spec

FloatArray = NDArray[np.float64]

#: Distance between profile samples along the final geometry (m).
GRID_STEP_M = 0.01
#: Wheel separation per model (m), from the RobotSpec (kept for callers that index by model name).
WHEEL_BASE_M = {m: robot_spec(m).wheel_base_m for m in ("create1", "create2")}
#: Wheel speed cap while spinning in place (m/s); a gentle spin keeps odometry reliable.
SPIN_WHEEL_SPEED_MPS = 0.2
#: Clearance held back by the profile (m): absorbs the µm-rounding of plan files (1e-6 per number), so
#: a plan re-profiled from its file still certifies with the 1e-9 m tolerance.
CLEARANCE_SLACK_M = 2e-6


def spec_of(robot: Robot) -> RobotSpec:
    """The RobotSpec of the mission robot's model."""
    return robot_spec(robot.model)


def wheel_base_m(robot: Robot) -> float:
    """The robot model's wheel separation (m)."""
    return spec_of(robot).wheel_base_m


def max_wheel_speed_mps(robot: Robot) -> float:
    """The firmware's per-wheel speed limit for the robot's model (m/s)."""
    return spec_of(robot).max_wheel_speed_mps


def outer_wheel_factor(radius_m: ArrayLike, robot: Robot) -> FloatArray:
    """Outer wheel speed / centre speed on an arc of radius R: 1 + b/(2R) (b the wheel base; 1 on a line).

    A differential drive at centre speed v on radius R runs its wheels at v·(1 ± b/(2R)); the outer one
    must stay within the firmware's 0.5 m/s per wheel. ``radius_m`` = inf means a straight line.
    """
    base = wheel_base_m(robot)
    r = np.asarray(radius_m, dtype=float)
    return np.vectorize(lambda x: kinematics.outer_wheel_factor(float(x), base), otypes=[float])(r)


def arc_speed_limit(radius_m: float, robot: Robot) -> float:
    """Highest centre speed on an arc of ``radius_m`` (m/s): the outer wheel at the firmware's wheel limit,
    and √(a_lat·R) when max_lateral_accel is set."""
    lim = kinematics.limit_drive(math.inf, radius_m, wheel_base_m(robot), max_wheel_speed_mps(robot))
    if robot.max_lateral_accel_mps2 is not None:
        lim = min(lim, math.sqrt(robot.max_lateral_accel_mps2 * radius_m))
    return lim


def r_min(speed_mps: ArrayLike, robot: Robot) -> FloatArray:
    """Minimum turning radius at speed v: max(min_turn_radius, v²/max_lateral_accel)."""
    v = np.asarray(speed_mps, dtype=float)
    r = np.full(v.shape, robot.min_turn_radius_m)
    if robot.max_lateral_accel_mps2 is not None:
        r = np.maximum(r, v * v / robot.max_lateral_accel_mps2)
    return r


def fillet_min_radius(robot: Robot) -> float:
    """Smallest corner arc radius: min_turn_radius, but at least half the wheel base.

    The schema allows min_turn_radius = 0 (r_min(v) then only comes from max_lateral_accel); an arc
    tighter than half the wheel base would need the inner wheel to run backwards, so corners are
    never rounded tighter than that. A larger radius still satisfies curvature ≤ 1/r_min(v).
    """
    return max(robot.min_turn_radius_m, spec_of(robot).half_track_m)


# ------------------------------------------------------------------------------------ turn timing


@functools.lru_cache(maxsize=64)
def spin_limits(robot: Robot) -> tuple[float, float]:
    """(max angular rate rad/s, angular acceleration rad/s²) for a turn in place.

    Cached per Robot (a frozen dataclass): every turn timed asks, and the planner's estimate times a
    turn for most of the thousands of polylines it ranks (issue 17).
    """
    half_base = spec_of(robot).half_track_m
    wheel_speed = min(SPIN_WHEEL_SPEED_MPS, robot.max_speed_mps, max_wheel_speed_mps(robot))
    return wheel_speed / half_base, min(robot.accel_mps2, robot.decel_mps2) / half_base


def spin_peak_wheel_speed_mps(sweep_rad: float, robot: Robot) -> float:
    """The fastest wheel speed of the spin through ``sweep_rad``: its peak rate times half the wheel base."""
    omega, alpha = spin_limits(robot)
    return min(omega, math.sqrt(abs(sweep_rad) * alpha)) * spec_of(robot).half_track_m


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


# ------------------------------------------------------------------------------------ limit curve


def node_margin_s(s: FloatArray) -> FloatArray:
    """Where each grid node's margin is taken: s_{i+1}, the far end of the later interval next to node i.

    m(s) grows with s, so m(s_{i+1}) is its largest value on both intervals next to node i, and it is the
    value the certificate's interval bound uses (m at the interval's end).
    """
    return np.concatenate((s[1:], s[-1:]))


def braking_limit(
    s: FloatArray, clearance: FloatArray, robot: Robot, safety: SafetyModel | None = None
) -> FloatArray:
    """min(max_speed, d⁻¹(c_node − m(s))) at grid samples ``s`` with clearance ``clearance``.

    c_node is the lower bound (c_i + c_{i+1} − Δs)/2 of the clearance over the intervals next to node i
    (clearance is 1-Lipschitz) less ``CLEARANCE_SLACK_M``; m is taken at the end of node i's later interval.
    """
    model = resolve_safety(robot, safety)
    c_int = 0.5 * (clearance[:-1] + clearance[1:] - np.diff(s)) - CLEARANCE_SLACK_M
    c_node = np.minimum(np.concatenate((c_int[:1], c_int)), np.concatenate((c_int, c_int[-1:])))
    return np.minimum(model.speed_limit(c_node, node_margin_s(s)), robot.max_speed_mps)


def even_samples(length: float, n: int) -> FloatArray:
    """``np.linspace(0.0, length, n + 1)`` (n ≥ 1), the same floats, without its 15 µs of overhead.

    As numpy computes it: k · (length / n), the last sample set to ``length`` exactly (and, when the
    step underflows to 0, k / n · length). Called once per drive segment of every trajectory built.
    """
    y = np.arange(n + 1, dtype=float)
    step = length / n
    if step == 0.0:
        y /= n
        y *= length
    else:
        y *= step
    y[-1] = length
    return y


def leg_grid(
    leg: list[DriveSegment],
    s0: float,
    robot: Robot,
    field_: ClearanceField,
    grid_step_m: float,
    safety: SafetyModel | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Grid one driving leg every ≤ ``grid_step_m``: (s, limit curve, clearance) at the samples.

    ``s`` counts from the trajectory's start (``s0`` at the leg's start), which is the distance driven the
    localization margin m(s) of ``safety`` (default: the paper's model of ``robot``) grows with.
    """
    s_list: list[FloatArray] = []
    c_list: list[FloatArray] = []
    offset = s0
    for g in leg:
        n = max(1, math.ceil(g.length_m / grid_step_m))
        local = even_samples(g.length_m, n)
        lim = arc_speed_limit(g.radius_m, robot) if isinstance(g, ArcSegment) else math.inf
        curv = np.full(n + 1, lim)
        if s_list:  # the junction sample is shared; it takes the lower limit of its two sides
            c_list[-1][-1] = min(c_list[-1][-1], lim)
            local, curv = local[1:], curv[1:]
        s_list.append(offset + local)
        c_list.append(curv)
        offset += g.length_m
    s = np.concatenate(s_list)
    per_segment = _segment_samples_clearance(leg, field_, grid_step_m)
    clearance = np.concatenate([c if k == 0 else c[1:] for k, c in enumerate(per_segment)])
    v_lim = braking_limit(s, clearance, robot, safety)
    return s, np.minimum(v_lim, np.concatenate(c_list)), clearance


def _segment_samples_clearance(
    leg: list[DriveSegment], field_: ClearanceField, grid_step_m: float
) -> list[FloatArray]:
    """Clearance at each segment's ⌈length/step⌉ + 1 evenly spaced samples (ends included).

    Memoized per segment on the field (PathClearance.memo): the planner's candidate routes and their
    shortcuts share most segments. The segments not yet known are measured in one query.
    """
    memo = memo_of(field_)
    keys = [("leg_grid", g, max(1, math.ceil(g.length_m / grid_step_m))) for g in leg]
    known: dict[object, FloatArray] = {}
    todo: list[tuple[object, FloatArray]] = []
    for g, key in zip(leg, keys, strict=True):
        if key in known:
            continue
        hit = None if memo is None else memo.get(key)
        if hit is not None:
            known[key] = hit
            continue
        pts = g.point_at(even_samples(g.length_m, key[2]))
        todo.append((key, pts))
        known[key] = pts  # replaced by its clearance below
    if todo:
        clear = np.asarray(field_.clearance(np.concatenate([p for _, p in todo])), dtype=float)
        offset = 0
        for todo_key, pts in todo:
            known[todo_key] = clear[offset : offset + len(pts)]
            offset += len(pts)
            if memo is not None:
                memo[todo_key] = known[todo_key]
    return [known[key] for key in keys]
