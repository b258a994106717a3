"""One loop step as a pure state machine: (state, odometry pose, dt) -> (next state, command, record).

Phases: ``align`` (turn in place to the path's start heading), ``track`` (follow the path to the next
stop), ``turn`` (a turn in place inside the plan), ``done``. No I/O and no clock here: the executive feeds
one step per sensor frame and sends the command; tests feed synthetic poses.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from create_vc.executive.governor import (
    WHEEL_MAX_MPS,
    SpeedLimits,
    govern_speed,
    spin_speed,
)
from create_vc.executive.monitor import StopReason
from create_vc.executive.reference import ReferencePath
from create_vc.executive.spin_pulse import SpinPulse, needs_pulses, spin_step
from create_vc.executive.tracking import TrackingGains, curvature_command
from create_vc.geometry import wrap_angle
from firmware_protocol import kinematics

#: Outer-wheel speed kept free for the steering correction when capping the plan on tight curves (m/s).
WHEEL_HEADROOM_MPS = 0.03
#: The creep floor off a stop is capped by the plan's speed this far ahead (m): 5 mm past a stop the
#: plan's own ramp is √(2·accel·5 mm) ≈ 0.03 m/s at 0.1 m/s², above the floor; on a certified slow
#: stretch it is the plan's speed there, so the floor never outruns the plan (issue 13).
CREEP_LEAD_M = 0.005
#: No progress for this long while tracking (or turning) means the robot cannot go on safely.
STALL_TIMEOUT_S = 5.0


@dataclass(frozen=True)
class Command:
    """What to send: ``drive`` (forward speed on a curvature), ``spin`` (wheel speed, + CCW), ``stop``, or
    ``wheels`` (explicit wheel speeds, from the speed-step dither)."""

    kind: str
    speed_mps: float = 0.0
    curvature_per_m: float = 0.0
    wheel_mps: float = 0.0
    left_mps: float = 0.0
    right_mps: float = 0.0

    @property
    def moving(self) -> bool:
        return (self.kind == "drive" and self.speed_mps != 0.0) or (
            self.kind == "spin" and self.wheel_mps != 0.0
        )


STOP = Command("stop")


@dataclass(frozen=True)
class LoopState:
    """Everything the loop remembers between steps."""

    phase: str = "align"
    leg: int = 0  # index into ReferencePath.stops(): the stop the robot is heading for
    s_m: float = 0.0
    speed_mps: float = 0.0  # last commanded forward speed (the real speed the governor decided)
    sent_mps: float = 0.0  # last forward speed sent: speed_mps / speed gain, rate-limited (see step)
    wheel_mps: float = 0.0  # last commanded spin wheel speed
    target_heading_rad: float = 0.0
    progress_time_s: float = 0.0  # last time progress was made (stall detection)
    progress_mark: float = 0.0  # s or |heading error| at that time
    travelled_m: float = 0.0  # distance driven so far (odometry)
    brake_overrides: int = 0
    turn_mps: float = 0.0  # last commanded half wheel-speed difference v·κ·b/2
    spin: SpinPulse = SpinPulse()  # the end of a turn in place on a robot with speed steps (spin_pulse.py)


@dataclass(frozen=True)
class StepResult:
    state: LoopState
    command: Command
    record: dict[str, Any]
    events: tuple[str, ...] = ()
    fault: StopReason | None = None


class LoopContext:
    """The fixed inputs of every step: the reference, the limits, the gains, the clearance query."""

    def __init__(
        self,
        ref: ReferencePath,
        limits: SpeedLimits,
        gains: TrackingGains,
        clearance_at: Callable[[float, float], float],
        loop_delay_s: float = 0.0,
    ) -> None:
        self.ref = ref
        #: The command-to-odometry delay (the link's measured round trip, s): a turn on a robot with speed
        #: steps waits this long before it looks at the heading again (spin_pulse.py).
        self.loop_delay_s = loop_delay_s
        self.limits = limits
        self.gains = gains
        self.clearance_at = clearance_at
        self.stops = ref.stops()
        #: Distance already driven before this path (earlier legs of a re-planned run), for the record; the
        #: margin m(s) carries on through the leg's own safety model (executive.replan.Replanner.safety).
        self.start_travelled_m = 0.0
        # Leave headroom for the tracking correction on top of the reference curve's outer wheel speed.
        ref.set_wheel_limit(WHEEL_MAX_MPS, limits.half_track_m, limits.decel_mps2, WHEEL_HEADROOM_MPS)

    def initial_state(self, time_s: float) -> LoopState:
        return LoopState(
            phase="align",
            target_heading_rad=self.ref.start_heading(),
            progress_time_s=time_s,
            progress_mark=math.inf,
            travelled_m=self.start_travelled_m,
        )


def _stalled(state: LoopState, time_s: float, mark: float, improving: bool) -> tuple[LoopState, bool]:
    if improving:
        return replace(state, progress_time_s=time_s, progress_mark=mark), False
    return state, time_s - state.progress_time_s > STALL_TIMEOUT_S


def sent_speed(
    state: LoopState,
    v_mps: float,
    v_safe_mps: float,
    kappa: float,
    speed_gain: float,
    dt_s: float,
    limits: SpeedLimits,
) -> float:
    """The forward speed to send so the robot really drives at ``v_mps`` with a measured speed gain.

    It moves toward v/gain by at most accel·dt/gain and decel·dt/gain per step, so the robot's real
    acceleration stays within the mission's limits while the gain estimate moves; only the braking
    monitor may cut faster (never more than v_safe/gain), and the outer wheel stays within 0.5 m/s.
    """
    if v_mps <= 0.0:
        return 0.0
    gain = speed_gain if speed_gain > 0.0 else 1.0
    target = v_mps / gain
    lo = state.sent_mps - limits.decel_mps2 * dt_s / gain
    hi = state.sent_mps + limits.accel_mps2 * dt_s / gain
    u = min(max(target, lo), hi)
    wheel_cap = kinematics.max_speed_on_curvature(kappa, 2.0 * limits.half_track_m, WHEEL_MAX_MPS)
    u = min(u, v_safe_mps / gain, wheel_cap)
    return max(u, 0.0)


def step(
    state: LoopState,
    time_s: float,
    pose: tuple[float, float, float],
    dt_s: float,
    ctx: LoopContext,
    speed_gain: float = 1.0,
) -> StepResult:
    """Advance the loop by one sensor frame. ``pose`` is the odometry (x, y, heading); ``speed_gain`` the
    measured ratio of real to sent forward speed (speed_gain.py), which the sent speed divides out."""
    x, y, heading = pose
    limits = ctx.limits
    record: dict[str, Any] = {"t": time_s, "phase": state.phase, "pose": [x, y, heading]}
    if state.phase == "done":
        return StepResult(state, STOP, record)

    if state.phase in ("align", "turn"):
        error = wrap_angle(state.target_heading_rad - heading)
        if needs_pulses(limits, ctx.loop_delay_s, dt_s):  # Create 2, slow link: pulses at the end
            pulse, w, settled = spin_step(
                state.spin, state.wheel_mps, error, time_s, dt_s, limits, ctx.loop_delay_s
            )
            state = replace(state, spin=pulse)
            record.update(spin_mode=pulse.mode)
        else:
            w = spin_speed(state.wheel_mps, error, dt_s, limits)
            settled = (
                abs(error) <= limits.spin_tolerance_rad
                and abs(state.wheel_mps) <= limits.decel_mps2 * dt_s + 1e-12
            )
        record.update(heading_error=-error, w_cmd=w, s=state.s_m)
        mark = abs(error)
        state, stalled = _stalled(
            state, time_s, min(mark, state.progress_mark), mark < state.progress_mark - 1e-3
        )
        if settled:
            nxt = replace(
                state,
                phase="track",
                wheel_mps=0.0,
                speed_mps=0.0,
                turn_mps=0.0,
                spin=SpinPulse(),
                progress_time_s=time_s,
                progress_mark=state.s_m,
            )
            return StepResult(
                nxt, STOP, record, (f"{state.phase} done, heading error {math.degrees(error):.2f}°",)
            )
        if stalled:
            return StepResult(
                replace(state, wheel_mps=0.0),
                STOP,
                record,
                fault=StopReason("stalled", "turn in place made no progress for 5 s"),
            )
        return StepResult(replace(state, wheel_mps=w), Command("spin", wheel_mps=w), record)

    # phase == "track"
    ref = ctx.ref
    s_stop = ctx.stops[state.leg]
    s_start = ctx.stops[state.leg - 1] if state.leg > 0 else 0.0
    ahead = max(0.1, 4.0 * state.speed_mps * dt_s + 0.05)
    proj = ref.project(x, y, heading, state.s_m, back_m=0.05, ahead_m=ahead, s_min_m=s_start, s_max_m=s_stop)
    # Dead reckoning drifts with distance: the monitor allows for the plan's localization margin m(s) at
    # the progress s, the margin the plan was certified with (create_vc.safety), inside govern_speed.
    travelled = state.travelled_m + max(proj.s_m - state.s_m, 0.0)
    margin = float(limits.model.localization_margin(proj.s_m))
    clearance = ctx.clearance_at(x, y)
    # Curvature feedforward averaged over a window as long as the ramp the wheel-difference rate limit
    # needs for the largest curvature step (an S-bend between two tightest arcs, 2/r_min), so the ramp is
    # centred on each joint.
    window = (
        2.0 * limits.half_track_m * state.speed_mps**2 / (limits.wheel_accel_mps2 * limits.min_turn_radius_m)
    )
    kappa_ref = proj.curvature_per_m
    if window > 1e-3:
        kappa_ref = ref.mean_curvature(proj.s_m - window / 2.0, proj.s_m + window / 2.0)
    kappa = curvature_command(kappa_ref, proj.lateral_error_m, proj.heading_error_rad, ctx.gains)
    remaining = s_stop - proj.s_m
    v_plan = min(ref.speed_at(proj.s_m), ref.wheel_cap_at(proj.s_m))
    s_ahead = min(proj.s_m + CREEP_LEAD_M, s_stop)
    v_ahead = min(ref.speed_at(s_ahead), ref.wheel_cap_at(s_ahead))
    decision = govern_speed(
        state.speed_mps, v_plan, remaining, clearance, kappa, dt_s, limits, proj.s_m, v_ahead
    )
    v = decision.speed_mps
    # Rate-limit the wheel-speed difference: a curvature step (line into arc) becomes a short ramp the
    # motors can follow, so the wheels do what the odometry's command-based prediction assumes (Create 1).
    turn = v * kappa * limits.half_track_m
    max_change = limits.wheel_accel_mps2 * dt_s
    turn = min(max(turn, state.turn_mps - max_change), state.turn_mps + max_change)
    if v > 0.0:
        kappa = turn / (v * limits.half_track_m)
    else:
        turn = 0.0
    u = sent_speed(state, v, decision.safe_speed_mps, kappa, speed_gain, dt_s, limits)
    record.update(
        s=proj.s_m,
        ref=[proj.x_m, proj.y_m, proj.heading_rad, proj.curvature_per_m],
        lateral_error=proj.lateral_error_m,
        heading_error=proj.heading_error_rad,
        clearance=clearance,
        localization_margin=margin,
        v_plan=v_plan,
        v_safe=decision.safe_speed_mps,
        v_cmd=v,
        v_sent=u,
        kappa_cmd=kappa,
        limit=decision.limit,
    )
    events: tuple[str, ...] = ()
    overrides = state.brake_overrides
    previous_speed = state.speed_mps
    if decision.brake_override:
        overrides += 1
        events = (f"braking monitor cut the speed to {v:.3f} m/s (clearance {clearance:.3f} m)",)
    state = replace(
        state,
        s_m=proj.s_m,
        speed_mps=v,
        sent_mps=u,
        brake_overrides=overrides,
        turn_mps=turn,
        travelled_m=travelled,
    )
    if remaining <= limits.stop_tolerance_m and previous_speed <= limits.decel_mps2 * dt_s + 1e-12:
        # Arrived at the stop: the last step down to 0 is within decel·dt.
        record["v_cmd"] = 0.0
        if state.leg + 1 >= len(ctx.stops):
            done = replace(state, phase="done", speed_mps=0.0, sent_mps=0.0)
            return StepResult(done, STOP, record, (*events, "goal reached"))
        nxt = replace(
            state,
            phase="turn",
            leg=state.leg + 1,
            speed_mps=0.0,
            sent_mps=0.0,
            wheel_mps=0.0,
            turn_mps=0.0,
            spin=SpinPulse(),
            target_heading_rad=ref.heading_after(s_stop),
            progress_time_s=time_s,
            progress_mark=math.inf,
        )
        return StepResult(nxt, STOP, record, (*events, f"stop at s = {s_stop:.3f} m for a turn in place"))
    state, stalled = _stalled(state, time_s, proj.s_m, proj.s_m > state.progress_mark + 1e-3)
    if stalled:
        return StepResult(
            replace(state, speed_mps=0.0, sent_mps=0.0),
            STOP,
            record,
            events,
            StopReason("stalled", f"no progress for 5 s (safe speed {decision.safe_speed_mps:.3f} m/s)"),
        )
    command = Command("drive", speed_mps=u, curvature_per_m=kappa) if u > 0.0 else STOP
    return StepResult(state, command, record, events)
