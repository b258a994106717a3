"""The speed governor: what forward speed to command this step, and why.

The target is the plan's speed at the current progress s (not at the elapsed time, so a robot running late
cannot enter a slow zone too fast), capped by the runtime braking monitor d⁻¹(clearance at the estimated
pose), by the braking curve to the next stop (a turn in place or the goal), and by the firmware's wheel
speed limit on a curve. The command then moves toward the target by at most accel·dt or decel·dt; only
the braking monitor may cut faster, and that is reported (``brake_override``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from create_vc.braking import stoppable_speed
from firmware_protocol import kinematics
from firmware_protocol.models import Model
from firmware_protocol.robot_spec import MAX_WHEEL_SPEED_MPS, robot_spec

WHEEL_MAX_MPS = MAX_WHEEL_SPEED_MPS  # OI limit on each wheel, both models (robot_spec)


@dataclass(frozen=True)
class SpeedLimits:
    """The robot's limits as the governor needs them (from the mission's Robot)."""

    max_speed_mps: float
    accel_mps2: float
    decel_mps2: float
    reaction_time_s: float = 0.0
    half_track_m: float = robot_spec(Model.CREATE2).half_track_m  # speed_limits() sets the model's
    creep_speed_mps: float = 0.02  # floor while away from a stop, so progress never stalls at v_plan(0) = 0
    # A command acts until the next frame (15 ms) and reaches the wheels a little later: the monitor adds
    # this to the mission's reaction time.
    monitor_latency_s: float = 0.03
    # Create 2's speed controller rounds each wheel to ~28.5 mm/s steps (C2 spec, docs/oi_notes.md §2.2),
    # so the wheels may run up to half a step faster than commanded: the monitor keeps that half step
    # in reserve.
    speed_step_mps: float = 0.0
    # Dead-reckoning error the braking monitor allows for (see dead_reckoning_margin): a residual
    # systematic part, 0.3 % of the distance driven (a heading bias of ~0.17° left after calibration),
    # plus `odometry_sigmas` standard deviations of the lateral drift that a random heading walk of
    # `odometry_heading_walk` rad/√m causes. 0.0026 rad/√m (0.15°/√m) is what the simulator's slip=0.005
    # (±0.5 % per wheel per 15 ms tick) gives at 0.5 m/s: after 20 m, 0.7° of heading and 13 cm (1σ) of
    # lateral drift that the encoders cannot see. Capped, so a long run slows down but is not stopped.
    odometry_drift_per_m: float = 0.003
    odometry_heading_walk: float = 0.0026
    odometry_sigmas: float = 2.0
    odometry_drift_cap_m: float = 0.3
    stop_tolerance_m: float = 0.003  # arrived at a stop when this close and (nearly) at rest
    stop_decel_fraction: float = 0.9
    # Change of the wheel-speed difference per second while tracking (each wheel ± this): a curvature step
    # becomes a ramp the motors follow, well inside their ~1.5 m/s² (simulator default).
    wheel_accel_mps2: float = 0.5
    min_turn_radius_m: float = 0.3  # the plan's tightest arcs, for the curvature feedforward window
    spin_speed_mps: float = 0.12  # wheel speed cap for turns in place
    spin_tolerance_rad: float = 0.01


@dataclass(frozen=True)
class SpeedDecision:
    """The commanded speed, the target it chased, which limit set the target, the safe speed."""

    speed_mps: float
    target_mps: float
    limit: str  # "plan", "creep", "brake", "stop", "wheel", "max"
    safe_speed_mps: float
    brake_override: bool


def safe_speed(clearance_m: float, limits: SpeedLimits) -> float:
    """The braking monitor's limit on the command: d⁻¹(c) with the loop's latency, less half a speed step."""
    v = float(
        stoppable_speed(clearance_m, limits.decel_mps2, limits.reaction_time_s + limits.monitor_latency_s)
    )
    return max(v - limits.speed_step_mps / 2.0, 0.0)


def dead_reckoning_margin(travelled_m: float, limits: SpeedLimits) -> float:
    """How much closer to a wall the true pose may be than the odometry says, after ``travelled_m``.

    A random heading walk of variance q·s (q = heading_walk², per metre) gives a lateral error of
    variance q·L³/3 after L metres (the integral of the heading error over the path); a systematic
    heading bias gives a lateral error growing linearly. The margin is the linear part plus
    ``odometry_sigmas`` standard deviations of the random part, capped.
    """
    length = max(travelled_m, 0.0)
    random_part = limits.odometry_heading_walk * math.sqrt(length**3 / 3.0)
    margin = limits.odometry_drift_per_m * length + limits.odometry_sigmas * random_part
    return min(margin, limits.odometry_drift_cap_m)


def rate_limited(previous_mps: float, target_mps: float, dt_s: float, limits: SpeedLimits) -> float:
    """Move from ``previous_mps`` toward ``target_mps``: |speed| grows by ≤ accel·dt, shrinks by ≤ decel·dt.

    A sign change goes through zero first (the step that reaches zero stops there).
    """
    up = limits.accel_mps2 * dt_s
    down = limits.decel_mps2 * dt_s
    if previous_mps == 0.0:
        return max(-up, min(up, target_mps))
    crossing = (previous_mps > 0.0 > target_mps) or (previous_mps < 0.0 < target_mps)
    goal = 0.0 if crossing else target_mps
    if abs(goal) > abs(previous_mps):
        return previous_mps + math.copysign(min(abs(goal) - abs(previous_mps), up), previous_mps)
    return previous_mps - math.copysign(min(abs(previous_mps) - abs(goal), down), previous_mps)


def govern_speed(
    previous_mps: float,
    plan_speed_mps: float,
    remaining_m: float,
    clearance_m: float,
    curvature_per_m: float,
    dt_s: float,
    limits: SpeedLimits,
) -> SpeedDecision:
    """The forward speed for this step (≥ 0) given the plan, the distance to the next stop, the clearance."""
    v_safe = safe_speed(clearance_m, limits)
    candidates = [(limits.max_speed_mps, "max")]
    if plan_speed_mps >= limits.creep_speed_mps:
        candidates.append((plan_speed_mps, "plan"))
    elif remaining_m > limits.stop_tolerance_m:
        candidates.append((limits.creep_speed_mps, "creep"))
    else:
        candidates.append((0.0, "stop"))
    # The braking curve to the stop point, v = √(2·f·decel·remaining) with f < 1: the plan's own end profile
    # with a reserve, so a robot running slightly ahead of its command (Create 2 speed steps, latency)
    # can still be brought back onto it within decel.
    stop_decel = limits.stop_decel_fraction * limits.decel_mps2
    candidates.append(
        (float(stoppable_speed(max(remaining_m - limits.stop_tolerance_m / 2, 0.0), stop_decel)), "stop")
    )
    wheel_cap = kinematics.max_speed_on_curvature(curvature_per_m, 2.0 * limits.half_track_m, WHEEL_MAX_MPS)
    candidates.append((wheel_cap, "wheel"))
    candidates.append((v_safe, "brake"))
    target, limit = min(candidates, key=lambda c: c[0])
    target = max(target, 0.0)
    v = rate_limited(previous_mps, target, dt_s, limits)
    override = False
    if v > v_safe:  # the monitor outranks the rate limit: drift toward an obstacle must slow the robot
        v, override = v_safe, True
    return SpeedDecision(v, target, limit, v_safe, override)


def spin_speed(previous_mps: float, heading_error_rad: float, dt_s: float, limits: SpeedLimits) -> float:
    """Wheel speed (+ = CCW) for a turn in place that removes ``heading_error_rad`` (target − current).

    A trapezoid on the wheel speed: ramps at accel, caps at ``spin_speed_mps``, and brakes along
    √(2·decel·b/2·|Δθ|) so it stops at the heading without overshoot.
    """
    brake = math.sqrt(2.0 * limits.decel_mps2 * limits.half_track_m * abs(heading_error_rad))
    target = math.copysign(min(limits.spin_speed_mps, brake), heading_error_rad)
    if abs(heading_error_rad) <= limits.spin_tolerance_rad:
        target = 0.0
    return rate_limited(previous_mps, target, dt_s, limits)
