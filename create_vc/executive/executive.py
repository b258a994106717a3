"""The mission run: connect, check the battery, Safe mode, align, track, stop at the goal, song, Passive.

The loop is clocked by the robot's sensor stream: one step per 15 ms frame (``Create.read_frame``), never
by sleeping. Every step checks the frame for faults, projects the odometry pose on the reference path,
runs the pure controller step (controller.py) and sends the command when it changed, or every
``refresh_s`` otherwise. Every way out — the goal, a fault, Ctrl-C, an exception — stops the wheels first.

If the host dies mid-run nothing can stop the robot: the OI keeps executing the last Drive command
(docs/oi_notes.md §7.5). The loop decides a command every frame, the last command of every exit path
it controls is a stop, and the README states the limit.

Command encoding: Drive with a radius in mm for |r| ≤ 2 m (straight code for κ = 0, spin codes for turns in
place); gentler curves, which the Drive radius cannot express, go out as Drive Direct wheel speeds, so the
curvature is continuous across the ±2000 mm limit. On Create 2 the wheel speeds are dithered over its
28.5 mm/s speed steps (dither.py) and sent as Drive Direct, each wheel exactly (see _Sender._quantize).
The forward speed sent is the governor's divided by the measured speed
gain (speed_gain.py; controller.sent_speed), so a motor that runs fast does not make the robot faster than
the braking monitor allowed.

Length: about 650 lines, kept as one module because the run's phases (connect, align, track, stop,
verified stop, summary) share one try/finally that owns the safety guarantee; splitting it would spread
the every-exit-path stop over several files. The pure parts already live beside it.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from create_vc.driver.create import Create
from create_vc.driver.errors import ConnectionLost, StreamStalled
from create_vc.driver.frames import SensorFrame
from create_vc.driver.motion import (
    MAX_RADIUS_M,
    DriveCommand,
    drive_command,
    drive_direct_command,
    spin_command,
)
from create_vc.driver.motion import STOP as STOP_COMMAND
from create_vc.driver.odometry import Pose2D
from create_vc.driver.stop import StopCheck, verified_stop
from create_vc.errors import CreateVcError, DeviceError
from create_vc.executive.controller import Command, LoopContext, LoopState, StepResult, step
from create_vc.executive.dither import WheelDither
from create_vc.executive.echo import EchoCheck
from create_vc.executive.governor import SpeedLimits
from create_vc.executive.monitor import StopReason, frame_fault, odometry_jump
from create_vc.executive.reference import ReferencePath
from create_vc.executive.speed_gain import SpeedGain
from create_vc.executive.telemetry import FORMAT, RunLog
from create_vc.executive.tracking import TrackingGains
from create_vc.geometry import wrap_angle
from create_vc.mission import Mission
from create_vc.safety import SafetyModel
from firmware_protocol import kinematics
from firmware_protocol.models import Mode
from firmware_protocol.robot_spec import STREAM_PERIOD_S, robot_spec

#: Resend an unchanged command this often (s). Motion commands change nearly every frame anyway; the
#: refresh covers a command byte lost on the wire.
REFRESH_S = 0.2
#: Below this battery fraction the run is refused; below WARN_BATTERY it warns.
MIN_BATTERY = 0.05
WARN_BATTERY = 0.2
#: The goal song (MIDI note, seconds): a rising C-major arpeggio, short enough not to delay the exit.
GOAL_SONG = ((72, 0.125), (76, 0.125), (79, 0.25))
GOAL_SONG_SLOT = 1
#: |radius| above this cannot be sent as a Drive radius (firmware limit ±2000 mm): those gentle curves
#: go out as Drive Direct wheel speeds instead, which express any curvature to 1 mm/s.
MAX_DRIVE_RADIUS_M = MAX_RADIUS_M


@dataclass(frozen=True)
class RunOptions:
    """How to run: Full instead of Safe mode, tracking gains, the goal song, the refresh interval."""

    full: bool = False
    gains: TrackingGains = field(default_factory=TrackingGains)
    song: bool = True
    refresh_s: float = REFRESH_S


@dataclass(frozen=True)
class TimeLost:
    """Tracking steps on which one limit held the command below the plan's speed at the same progress."""

    limit: str  # "brake" (monitor), "stop", "wheel", "max", "rate" (accel/decel ramp behind the plan)
    steps: int
    duration_s: float
    lost_s: float  # Σ dt·(1 − v_cmd/v_plan): the time the slower speed costs over that stretch
    first_s_m: float
    last_s_m: float

    def describe(self) -> str:
        return (
            f"{self.limit} limit for {self.duration_s:.2f} s ({self.steps} steps, s = {self.first_s_m:.2f}"
            f"–{self.last_s_m:.2f} m): {self.lost_s:.2f} s lost"
        )


#: Speed below the plan's (m/s) that counts as held down (the plan's speed is linear between samples).
_BELOW_PLAN_MPS = 1e-3


@dataclass(frozen=True)
class RunResult:
    """What happened: exit code (0 goal, 1 safety stop, 3 device), the reason, where, and the figures."""

    exit_code: int
    reason: str
    stop_code: str | None
    final_pose: tuple[float, float, float]
    final_s_m: float
    final_position_error_m: float  # odometry pose to the goal
    travel_time_s: float  # from the first loop step (start turn included, as in the plan) to the stop
    plan_time_s: float
    max_lateral_error_m: float
    #: min over tracking steps of c − m(s) − d(v_cmd) with the plan's safety model, at the odometry pose
    min_braking_margin_m: float
    steps: int
    step_cpu_median_s: float
    step_cpu_p99_s: float
    brake_overrides: int
    warnings: tuple[str, ...] = ()
    phase: str = "track"  # the loop's phase at the end; "connect" if it never ran a step
    #: min over tracking steps of c(true pose) − d(v_cmd) (simulator truth; None on a robot)
    true_min_braking_margin_m: float | None = None
    track_steps: int = 0
    monitor_bound_steps: int = 0  # tracking steps whose target the braking monitor set (limit "brake")
    #: where the command fell below the plan's speed, by the limit that held it down (governor names,
    #: "rate" for the accel/decel ramp lagging the plan)
    time_lost: tuple[TimeLost, ...] = ()

    @property
    def monitor_bound_share(self) -> float:
        """Share of tracking steps on which the braking monitor, not the plan, set the speed."""
        return self.monitor_bound_steps / self.track_steps if self.track_steps else 0.0

    @property
    def ok(self) -> bool:
        return self.exit_code == 0

    def message(self) -> str:
        """One line for the user."""
        x, y, h = self.final_pose
        where = f"at x={x:.3f} y={y:.3f} heading={math.degrees(h):.1f}° s={self.final_s_m:.3f} m"
        if self.phase == "connect":
            where = "before the first step, at the start pose"
        if self.ok:
            text = (
                f"goal reached in {self.travel_time_s:.2f} s (plan {self.plan_time_s:.2f} s), final position "
                f"error {self.final_position_error_m * 1000:.1f} mm (odometry), max lateral error "
                f"{self.max_lateral_error_m * 1000:.1f} mm"
            )
            lost = max(self.time_lost, key=lambda x: x.lost_s, default=None)
            if lost is not None and lost.lost_s >= 0.05:
                text += f"; slowest: {lost.describe()}"
            return text
        text = f"run stopped: {self.reason} {where}"
        if self.stop_code in ("connection", "unconfirmed") and "may still be moving" not in text:
            # The wheels keep the last command (docs/oi_notes.md §7.5); nothing can reach the robot now.
            text += "; the robot may still be moving: switch it off"
        return text


def speed_limits(
    mission: Mission, model: str | None = None, safety: SafetyModel | None = None
) -> SpeedLimits:
    """The governor's limits for a mission's robot, on ``model`` (default the mission's): its wheel base,
    on Create 2 the speed steps, and the safety model the monitor enforces (``safety``, the plan's; by
    default the one a plan of this mission is made with now, create_vc.planner.default_safety).

    A plan made for one model and driven on the other (``--model``) keeps its margins, but the monitor
    takes the driven model's command latency and speed reserve where they are larger: the plan's model
    does not know the Create 2's speed steps, and the monitor must hold for the robot that drives.
    """
    robot = mission.robot
    if safety is None:
        from create_vc.planner.planner import default_safety

        safety = default_safety(mission)
    model = model or robot.model
    spec = robot_spec(model)
    if model != robot.model:
        driven = SafetyModel.for_robot(dataclasses.replace(robot, model=model))  # type: ignore[arg-type]
        safety = dataclasses.replace(
            safety,
            latency_s=max(safety.latency_s, driven.latency_s),
            speed_reserve_mps=max(safety.speed_reserve_mps, driven.speed_reserve_mps),
        )
    return SpeedLimits(
        max_speed_mps=robot.max_speed_mps,
        accel_mps2=robot.accel_mps2,
        decel_mps2=robot.decel_mps2,
        reaction_time_s=robot.reaction_time_s,
        half_track_m=spec.half_track_m,
        speed_step_mps=spec.speed_step_mps,
        min_turn_radius_m=robot.min_turn_radius_m,
        safety=safety,
    )


def motion_request(command: Command, half_track_m: float) -> tuple[str, tuple[float, ...]]:
    """The Create method and arguments for a controller command: drive, spin, drive_direct or stop."""
    if command.kind == "spin" and command.wheel_mps != 0.0:
        return "spin", (command.wheel_mps,)
    if command.kind == "wheels":
        return "drive_direct", (command.left_mps, command.right_mps)
    if command.kind != "drive" or command.speed_mps == 0.0:
        return "stop", ()
    v, kappa = command.speed_mps, command.curvature_per_m
    if kappa == 0.0:
        return "drive", (v, math.inf)
    if abs(kappa) >= 1.0 / MAX_DRIVE_RADIUS_M:
        return "drive", (v, 1.0 / kappa)
    # A gentle curve beyond the Drive radius range: wheel speeds v(1 ∓ κ·b/2), continuous with the
    # ±2000 mm Drive arc at the boundary and with straight at κ = 0.
    return "drive_direct", kinematics.curvature_wheel_speeds(v, kappa, 2.0 * half_track_m)


_PURE = {
    "drive": drive_command,
    "spin": spin_command,
    "drive_direct": drive_direct_command,
    "stop": lambda: STOP_COMMAND,
}


def to_drive_command(command: Command, half_track_m: float) -> DriveCommand:
    """The OI command (opcode and firmware integers) a controller command becomes; pure."""
    name, args = motion_request(command, half_track_m)
    return _pure_command(name, args, half_track_m)


def _pure_command(name: str, args: tuple[float, ...], half_track_m: float) -> DriveCommand:
    """What ``Create.<name>(*args)`` sends; a Drive arc's outer wheel is limited on this axle, as there."""
    if name == "drive":
        speed_mps, radius_m = args
        return drive_command(speed_mps, radius_m, wheel_base_m=2.0 * half_track_m)
    return _PURE[name](*args)  # type: ignore[operator, no-any-return]


class _Sender:
    """Sends commands through the Create only when they change or the refresh interval has passed."""

    def __init__(self, create: Create, refresh_s: float, half_track_m: float, speed_step_mps: float) -> None:
        self.dither = WheelDither(speed_step_mps, half_track_m) if speed_step_mps > 0.0 else None
        self.create = create
        self.refresh_s = refresh_s
        self.half_track_m = half_track_m
        self.last: DriveCommand | None = None
        self.last_time = -math.inf
        self.io_s = 0.0  # time the last send spent in the driver and port (excluded from step CPU)

    def send(self, command: Command, now_s: float) -> tuple[DriveCommand, bool]:
        """Send ``command`` if it differs from the last one sent or the refresh is due; (OI command, sent)."""
        command = self._quantize(command)
        name, args = motion_request(command, self.half_track_m)
        oi = _pure_command(name, args, self.half_track_m)
        self.io_s = 0.0
        if oi == self.last and now_s - self.last_time < self.refresh_s:
            return oi, False
        t0 = time.thread_time()
        sent = getattr(self.create, name)(*args)
        self.io_s = time.thread_time() - t0
        self.last, self.last_time = sent, now_s
        return sent, True

    def _quantize(self, command: Command) -> Command:
        """On Create 2, a forward command becomes step-multiple wheel speeds (see dither.py), sent as
        Drive Direct (145: each wheel in mm/s), never converted back into a Drive arc.

        Why not Drive (137): its radius is whole mm, so a pivot pair such as (0, 28.5 mm/s) becomes a
        radius of 117 mm (b/2 is 117.5), which the firmware turns into wheel commands of (-0.06, 28.06)
        mm/s. The speed steps stop that wheel all the same, but Create 2's encoders are not quadrature:
        they count in the commanded direction (docs/oi_notes.md §3), so its coast-down from 28.5 mm/s
        counted backward. The ideal simulator's Create 2 missions ended 13-20 mrad off the true heading
        (25 mm off the true position on the corridor) instead of within three counts over the axle
        (tests/executive/test_executive_create2_odometry.py).
        """
        if self.dither is None:
            return command
        if command.kind != "drive" or command.speed_mps <= 0.0:
            self.dither.reset()
            return command
        left, right = self.dither.wheels(command.speed_mps, command.curvature_per_m)
        return Command("wheels", left_mps=left, right_mps=right) if left or right else Command("stop")


def start_pose(mission: Mission, ref: ReferencePath) -> Pose2D:
    """Where the odometry starts: the mission's start; its heading, else the plan's first heading."""
    heading = mission.start.heading_rad
    if heading is None:
        first_turn = ref.turns[0] if ref.turns and ref.turns[0].s_m == 0.0 else None
        heading = first_turn.heading_before_rad if first_turn is not None else ref.start_heading()
    return Pose2D(mission.start.x_m, mission.start.y_m, heading)


def _check_link(create: Create, safety: SafetyModel | None) -> list[str]:
    """A warning when the link's round trip, measured at connect, is longer than the plan allows for."""
    rtt = create.link_latency_s
    if safety is None:
        return []
    over = safety.link_shortfall_s(create.spec.stream_period_s, rtt)
    # 2 ms of slack: the round trip is a median of a few pings and jitters by about a byte time.
    if rtt is None or over <= 0.002:
        return []
    allowed = safety.link_allowance_s(create.spec.stream_period_s)
    return [
        f"the link's round trip is {rtt * 1000:.0f} ms, {over * 1000:.0f} ms more than the "
        f"{allowed * 1000:.0f} ms the plan was certified for: braking starts that much later than planned; "
        "record it in the robot profile (create-vc calibrate) and plan with --robot"
    ]


def _check_battery(create: Create, log: RunLog) -> list[str]:
    values = create.query([22, 25, 26])
    charge, capacity = values.get(25, 0), values.get(26, 0)
    warnings: list[str] = []
    if capacity > 0:
        fraction = charge / capacity
        log.write(
            "event",
            t=create.clock.now(),
            event="battery",
            charge_mah=charge,
            capacity_mah=capacity,
            voltage_v=values.get(22, 0) / 1000.0,
        )
        if fraction < MIN_BATTERY:
            raise DeviceError(
                f"battery on {create.port_name} at {fraction:.0%} ({charge} of {capacity} mAh); "
                f"charge it before a run"
            )
        if fraction < WARN_BATTERY:
            warnings.append(f"battery low: {fraction:.0%} ({charge} of {capacity} mAh)")
    return warnings


def execute(
    create: Create,
    ref: ReferencePath,
    mission: Mission,
    *,
    clearance_at: Callable[[float, float], float],
    options: RunOptions | None = None,
    log: RunLog | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
    warn: Callable[[str], None] | None = None,
    interrupted: Callable[[], str | None] | None = None,
    before_summary: Callable[[RunLog], None] | None = None,
    watch: Any = None,
    replanner: Any = None,
    safety: SafetyModel | None = None,
    truth_trace: Callable[[], Sequence[Any]] | None = None,
) -> RunResult:
    """Run the plan on ``create`` (not yet connected; this owns the session and closes it).

    Returns a RunResult; never raises once the loop runs: a fault, Ctrl-C or any exception in the loop
    stops the wheels and becomes a result with exit code 1 (a lost connection: 3). Before the loop, a robot
    that does not answer, refuses the mode or has a flat battery raises DeviceError (exit 3).
    ``interrupted`` is polled once per frame: a stop reason (a signal, create_vc.cli.signals) ends the
    run like Ctrl-C, from the loop rather than from inside driver I/O.

    Every exit path that sent motion ends with the verified stop (driver/stop.py): the stop seen obeyed
    in a checksummed frame, else link recovery, else exit 3 "the robot may still be moving". The log
    gets an event for every stop reason (``fault`` or ``stop``) and each stop command of the loop
    (``stop_command``); the summary line comes last (also when the run is refused before the loop) and
    holds the stop commands sent after the loop and the verified stop's outcome (``stop``);
    ``before_summary`` writes more lines (the simulator's truth) before it.

    ``watch`` (early_warning.EarlyWarning) sees every checksummed frame's step and may cap its speed or
    stop for an obstacle on the way; ``replanner`` (replan.Replanner) turns the stops it handles into a
    back-off and a new leg, driven by the same loop, until the goal or a stop it does not handle.
    The braking monitor enforces ``safety``, else the plan's model (``ref.safety``, from the plan file),
    else the model a plan of ``mission`` is made with now. ``truth_trace`` (simulator only) returns the
    true poses (items with time_s, x_m, y_m), for the summary's true braking margin.
    """
    options = options or RunOptions()
    log = log or RunLog(None)
    warn = warn or (lambda _msg: None)
    limits = speed_limits(mission, create.model.value, safety if safety is not None else ref.safety)
    ctx = LoopContext(ref, limits, options.gains, clearance_at)
    warnings: list[str] = []
    tracker = _Tracker(ref, mission, limits)
    result: RunResult
    in_loop = False
    started = False  # the loop began, so a motion command may have been sent
    refused: BaseException | None = None
    check: StopCheck | None = None
    stops: list[dict[str, Any]] = []  # the stop commands after the loop and the verified stop's steps
    try:
        create.connect()
        ctx.loop_delay_s = create.link_latency_s or 0.0  # measured at connect (spin_pulse.py waits this)
        for w in _check_link(create, limits.safety):
            warnings.append(w)
            warn(w)
        for w in _check_battery(create, log):
            warnings.append(w)
            warn(w)
        if options.full:
            w = "Full mode: the firmware's cliff and wheel-drop safety stops are off"
            warnings.append(w)
            warn(w)
            create.full()
        else:
            create.safe()
        expected_mode = Mode.FULL if options.full else Mode.SAFE
        create.odometry.reset(start_pose(mission, ref))
        sender = _Sender(create, options.refresh_s, limits.half_track_m, limits.speed_step_mps)
        create.start_stream(watch.stream_ids(create) if watch is not None else None)
        log.write(
            "event",
            t=create.clock.now(),
            event="start",
            mode=expected_mode.name.lower(),
            start_pose=list(create.pose),
        )
        in_loop = started = True
        outcome = _loop(create, ctx, expected_mode, sender, tracker, log, progress, interrupted, watch)
        while outcome is not None and replanner is not None and replanner.handles(outcome[1]):
            leg = replanner.recover(create, outcome[1], expected_mode, interrupted)  # stops confirmed inside
            if isinstance(leg, StopReason):
                outcome = (1, leg)
                break
            # The new leg's plan records the model it was certified under (the first plan's, its margin
            # m(s) carried on from the distance driven so far: Replanner.safety); the monitor enforces it.
            limits = speed_limits(leg.mission, create.model.value, leg.ref.safety)
            tracker.limits = limits
            ctx = LoopContext(
                leg.ref, limits, options.gains, leg.clearance_at, create.link_latency_s or 0.0
            )
            ctx.start_travelled_m = leg.travelled_m
            tracker.ref, tracker.end_time, sender.last = leg.ref, None, None
            outcome = _loop(create, ctx, expected_mode, sender, tracker, log, progress, interrupted, watch)
        in_loop = False
        if outcome is None:  # goal reached
            check = _verified_stop(create, stops)  # before the song and Passive: the loop's last stop
            if options.song:
                try:
                    create.define_song(GOAL_SONG_SLOT, GOAL_SONG)
                    create.play_song(GOAL_SONG_SLOT)
                except CreateVcError:
                    pass
            create.passive()
            result = tracker.result(0, "goal reached", None, create.pose, warnings)
        else:
            _safe_stop(create, stops)
            result = tracker.result(outcome[0], outcome[1].detail, outcome[1].code, create.pose, warnings)
    except ConnectionLost as error:
        _safe_stop(create, stops)
        result = tracker.result(3, " ".join(str(error).split()), "connection", create.pose, warnings)
        _stop_event(create, log, "connection", result.reason)
    except KeyboardInterrupt as error:
        _safe_stop(create, stops)
        reason = getattr(error, "reason", "interrupted (Ctrl-C)")  # a StopSignal names its signal
        result = tracker.result(1, reason, "interrupted", create.pose, warnings)
        _stop_event(create, log, "interrupted", reason)
    except Exception as error:
        _safe_stop(create, stops)
        text = " ".join(str(error).split()) or "no message"
        if not in_loop:
            # connect, mode or battery failures: DeviceError (exit 3) from the driver, re-raised after
            # the summary line, so a refused run's log is complete too
            refused = error
            code = getattr(error, "exit_code", 3)
            result = tracker.result(code, text, "refused", create.pose, warnings)
            _stop_event(create, log, "refused", text)
        else:
            log.write("event", t=create.clock.now(), event="exception", traceback=traceback.format_exc())
            result = tracker.result(
                1, f"unexpected error ({type(error).__name__}: {text})", "exception", create.pose, warnings
            )
    except BaseException:
        _safe_stop(create, stops)
        raise
    finally:
        # Every exit path that may have sent motion, exceptions included; a refusal before the loop sent
        # only the stop above (no motion), so there is nothing to confirm.
        if check is None and started and create.last_command is not None and not create.detached:
            check = _verified_stop(create, stops)
        create.close()
    if check is not None and not check.confirmed and result.stop_code != "connection":
        result = dataclasses.replace(
            result,
            exit_code=3,
            stop_code="unconfirmed",
            reason=f"{result.reason}; the stop could not be confirmed (tried: {check.describe()})",
        )
    elif check is not None and not check.confirmed:
        result = dataclasses.replace(result, reason=f"{result.reason} (tried: {check.describe()})")
    if before_summary is not None:
        try:
            before_summary(log)
        except Exception:  # noqa: BLE001 - extra lines must never cost the summary
            pass
    if truth_trace is not None:
        try:
            result = dataclasses.replace(
                result, true_min_braking_margin_m=tracker.true_margin(truth_trace(), clearance_at)
            )
        except Exception:  # noqa: BLE001 - a truth figure must never cost the summary
            pass
    summary = tracker.summary(result)
    summary["stop"] = {
        "confirmed": None if check is None else check.confirmed,
        "confirmed_at": None if check is None else check.confirmed_at_s,
        "tried": [] if check is None else list(check.tried),
        "steps": stops,  # every stop command sent after the loop, and the verified stop's outcome
    }
    log.write("summary", **summary)
    if refused is not None:
        if check is not None and not check.confirmed:
            raise DeviceError(f"{result.reason}; the robot may still be moving: switch it off") from None
        raise refused
    return result


def _stop_event(create: Create, log: RunLog, code: str, detail: str) -> None:
    """The event of a stop reason the loop did not log itself (a lost port, a signal, a refusal)."""
    log.write("event", t=_now(create), event="stop", code=code, detail=detail)


def _now(create: Create) -> float | None:
    try:
        return float(create.clock.now())
    except Exception:  # noqa: BLE001 - a clock behind a dead port
        return None


def _verified_stop(create: Create, stops: list[dict[str, Any]]) -> StopCheck:
    """The verified stop (driver/stop.py), its commands and outcome recorded in ``stops``; never raises."""

    def note(kind: str, fields: Any) -> None:
        stops.append({"t": _now(create), **dict(fields), "step": kind})

    try:
        return verified_stop(create, note)
    except Exception as error:  # noqa: BLE001 - the outcome says what happened
        return StopCheck(False, (f"the stop check failed: {type(error).__name__}: {error}",))


def _safe_stop(create: Create, stops: list[dict[str, Any]] | None = None) -> None:
    """Stop the wheels, never raising (the port may be gone); the stop command is recorded."""
    try:
        if not create.closed:
            create.stop()
            if stops is not None:
                stops.append({"t": _now(create), "step": "stop_command", "command": "drive_direct 0 0"})
    except Exception:  # noqa: BLE001 - close() tries again
        pass


def _stop_now(create: Create, log: RunLog) -> None:
    """The loop's stop for a fault: Drive Direct 0 at once, then logged."""
    create.stop()
    log.write("event", t=create.clock.now(), event="stop_command", command="drive_direct 0 0")


def _loop(
    create: Create,
    ctx: LoopContext,
    expected_mode: Mode,
    sender: _Sender,
    tracker: _Tracker,
    log: RunLog,
    progress: Callable[[dict[str, Any]], None] | None,
    interrupted: Callable[[], str | None] | None = None,
    watch: Any = None,
) -> tuple[int, StopReason] | None:
    """The stream-clocked loop: None at the goal, else (exit code, reason) once the wheels are stopped."""
    state: LoopState | None = None
    previous_time: float | None = None
    previous_pose: tuple[float, float, float] | None = None
    gain = SpeedGain()
    echo = EchoCheck.for_link(create.link_latency_s, create.spec.stream_period_s)
    while True:
        try:
            frame: SensorFrame = create.read_frame()
        except StreamStalled as error:
            _stop_now(create, log)
            tracker.note_stop_step(create.clock.now())
            reason = StopReason("stream", f"lost sensor stream: {error}")
            log.write("event", t=create.clock.now(), event="fault", code=reason.code, detail=reason.detail)
            return 1, reason
        t0 = time.thread_time()
        now = frame.time_s
        # The pose at this frame (driver frames.py): frames handed out late (a USB batch, those queued while
        # a Create 1 query paused the stream) must not see the odometry's later pose.
        pose = tuple(frame.pose if frame.pose is not None else create.pose)
        assert len(pose) == 3
        why = interrupted() if interrupted is not None else None
        if why is not None:
            _stop_now(create, log)
            tracker.note_stop_step(now)
            log.write("event", t=now, event="stop", code="interrupted", detail=why)
            return 1, StopReason("interrupted", why)
        # Safety decisions from checksummed data only: a Create 1 Query List reply (``queried``, no
        # checksum) feeds the odometry (after the driver's plausibility check), never a stop or a mode.
        fault = None if frame.queried else frame_fault(frame, expected_mode)
        if fault is None and not frame.queried:
            fault = echo.check(frame.values, now)
        dt = STREAM_PERIOD_S if previous_time is None else max(now - previous_time, 1e-3)
        if fault is None and previous_pose is not None:
            fault = odometry_jump(previous_pose, pose, dt, 2.0 * ctx.limits.half_track_m)  # type: ignore[arg-type]
        if fault is not None:
            _stop_now(create, log)  # at once, before anything else
            tracker.note_stop_step(now)
            log.write(
                "event",
                t=now,
                event="fault",
                code=fault.code,
                detail=fault.detail,
                pose=list(pose),
                s=tracker.s,
            )
            return 1, fault
        if state is None:
            state = ctx.initial_state(now)
        used_gain = gain.gain
        result: StepResult = step(state, now, pose, dt, ctx, used_gain)  # type: ignore[arg-type]
        if watch is not None:  # the early warning: sightings from checksummed frames only
            result = watch.apply({} if frame.queried else frame.values, pose, result, ctx)
        command, sent = sender.send(result.command, now)
        if sent:
            echo.sent(command, now)
        gain.observe(
            _forward_travel(previous_pose, pose),  # type: ignore[arg-type]
            dt,
            result.command.speed_mps if result.command.kind == "drive" else 0.0,
            _mean_speed(command, ctx.limits.half_track_m),
        )
        # The step's own compute time: everything from the frame to the command, less the port write.
        tracker.observe(result, now, time.thread_time() - t0 - sender.io_s, create.odometry.velocity.v_mps)
        record = result.record
        record["cmd"] = _command_fields(command)
        record["sent"] = sent
        record["v_meas"] = create.odometry.velocity.v_mps
        record["speed_gain"] = used_gain  # the estimate this step's sent speed divided out
        if result.events:
            record["events"] = list(result.events)
        log.write("step", **record)
        if progress is not None:
            progress(tracker.progress())
        if result.fault is not None:
            _stop_now(create, log)
            log.write("event", t=now, event="fault", code=result.fault.code, detail=result.fault.detail)
            return 1, result.fault
        state = result.state
        previous_time, previous_pose = now, pose
        if state.phase == "done":
            return None


def _forward_travel(previous: tuple[float, float, float] | None, pose: tuple[float, float, float]) -> float:
    """The odometry's travel along its mean heading between two poses (m, + forward)."""
    if previous is None:
        return 0.0
    mid = previous[2] + 0.5 * wrap_angle(pose[2] - previous[2])
    return (pose[0] - previous[0]) * math.cos(mid) + (pose[1] - previous[1]) * math.sin(mid)


def _mean_speed(command: DriveCommand, half_track_m: float) -> float:
    """The forward speed (m/s) an OI command asks of the wheels' mean."""
    left, right = command.wheel_speeds_mps(2.0 * half_track_m)
    return 0.5 * (left + right)


def _command_fields(command: DriveCommand) -> dict[str, Any]:
    if command.radius_mm is not None:
        return {"op": command.opcode, "v_mm_s": command.velocity_mm_s, "r_mm": command.radius_mm}
    return {"op": command.opcode, "left_mm_s": command.left_mm_s, "right_mm_s": command.right_mm_s}


class _Tracker:
    """Running figures of the run: progress, errors, braking margin, step CPU times."""

    def __init__(self, ref: ReferencePath, mission: Mission, limits: SpeedLimits) -> None:
        self.ref = ref
        self.mission = mission
        self.limits = limits
        self.s = 0.0
        self.phase = "connect"
        self.speed = 0.0
        self.v_meas = 0.0
        self.start_time: float | None = None
        self.end_time: float | None = None
        self.max_lateral = 0.0
        self.min_margin = math.inf
        self.cpu: list[float] = []
        self.overrides = 0
        self.last_time: float | None = None
        self.track_steps = 0
        self.bound_steps = 0
        self.lost: dict[str, list[float]] = {}  # limit -> [steps, duration, lost, first s, last s]
        self.track_log: list[tuple[float, float]] = []  # (t, v_cmd) of each tracking step
        self.previous_t: float | None = None

    def observe(self, result: StepResult, now: float, cpu_s: float, v_meas: float) -> None:
        rec = result.record
        self.phase = result.state.phase
        self.cpu.append(cpu_s)
        self.last_time = now
        self.v_meas = v_meas
        self.overrides = result.state.brake_overrides
        if self.start_time is None:
            self.start_time = now  # travel time counts from the first step, the start turn included
        dt = 0.0 if self.previous_t is None else now - self.previous_t
        self.previous_t = now
        if rec.get("phase") == "track":
            self.s = rec["s"]
            self.speed = rec["v_cmd"]
            self.max_lateral = max(self.max_lateral, abs(rec["lateral_error"]))
            margin = float(self.limits.model.braking_margin(rec["clearance"], rec["s"], rec["v_cmd"]))
            self.min_margin = min(self.min_margin, margin)
            self._count_limits(rec, dt)
            self.track_log.append((now, rec["v_cmd"]))
        if result.state.phase == "done" and self.end_time is None:
            self.end_time = now

    def _count_limits(self, rec: dict[str, Any], dt: float) -> None:
        """Count the monitor binding and the time each limit held the command below the plan."""
        self.track_steps += 1
        limit = rec.get("limit", "plan")
        if limit == "brake":
            self.bound_steps += 1
        v_plan, v = rec.get("v_plan", 0.0), rec["v_cmd"]
        if v_plan > self.limits.creep_speed_mps and v < v_plan - _BELOW_PLAN_MPS:
            key = "rate" if limit in ("plan", "creep") else limit
            entry = self.lost.setdefault(key, [0, 0.0, 0.0, rec["s"], rec["s"]])
            entry[0] += 1
            entry[1] += dt
            entry[2] += dt * (1.0 - v / v_plan)
            entry[4] = rec["s"]

    def true_margin(
        self, trace: Sequence[Any], clearance_at: Callable[[float, float], float]
    ) -> float | None:
        """min over tracking steps of c(true pose at the step's time) − d(v_cmd), from a truth trace."""
        if not trace or not self.track_log:
            return None
        import numpy as np

        times = np.array([p.time_s for p in trace])
        model = self.limits.model
        best = math.inf
        for t, v in self.track_log:
            k = min(int(np.searchsorted(times, t, side="right")) - 1, len(trace) - 1)
            pose = trace[max(k, 0)]
            best = min(best, clearance_at(pose.x_m, pose.y_m) - float(model.braking_distance(v)))
        return best if math.isfinite(best) else None

    def note_stop_step(self, now: float) -> None:
        if self.end_time is None:
            self.end_time = now

    def progress(self) -> dict[str, Any]:
        remaining = max(self.ref.length_m - self.s, 0.0)
        plan_t = self.ref.plan_time_at(self.s)
        if self.phase in ("connect", "align"):
            # At s = 0 the plan's time is the end of the start turn; count only the part of it done.
            started, last = self.start_time, self.last_time
            done = 0.0 if started is None or last is None else last - started
            plan_t = min(plan_t, max(done, 0.0))
        eta = max(self.ref.travel_time_s - plan_t, 0.0)
        return {
            "phase": self.phase,
            "s": self.s,
            "length": self.ref.length_m,
            "remaining": remaining,
            "speed": self.speed,
            "v_meas": self.v_meas,
            "eta": eta,
        }

    def result(
        self, code: int, reason: str, stop_code: str | None, pose: Any, warnings: list[str]
    ) -> RunResult:
        cpu = sorted(self.cpu) or [0.0]
        p99 = cpu[min(len(cpu) - 1, int(math.ceil(0.99 * len(cpu))) - 1)]
        goal = self.mission.goal
        x, y, h = (float(v) for v in pose)
        travel = 0.0
        if self.start_time is not None:
            end = self.end_time if self.end_time is not None else self.last_time
            travel = (end if end is not None else self.start_time) - self.start_time
        return RunResult(
            exit_code=code,
            reason=reason,
            stop_code=stop_code,
            final_pose=(x, y, h),
            final_s_m=self.s,
            final_position_error_m=math.hypot(x - goal.x_m, y - goal.y_m),
            travel_time_s=travel,
            plan_time_s=self.ref.travel_time_s,
            max_lateral_error_m=self.max_lateral,
            min_braking_margin_m=self.min_margin if math.isfinite(self.min_margin) else 0.0,
            steps=len(self.cpu),
            step_cpu_median_s=statistics.median(cpu),
            step_cpu_p99_s=p99,
            brake_overrides=self.overrides,
            warnings=tuple(warnings),
            phase=self.phase,
            track_steps=self.track_steps,
            monitor_bound_steps=self.bound_steps,
            time_lost=tuple(
                TimeLost(k, int(e[0]), e[1], e[2], e[3], e[4])
                for k, e in sorted(self.lost.items(), key=lambda kv: -kv[1][2])
            ),
        )

    def summary(self, result: RunResult) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "exit_code": result.exit_code,
            "reason": result.reason,
            "stop_code": result.stop_code,
            "final_pose": list(result.final_pose),
            "final_s": result.final_s_m,
            "final_position_error": result.final_position_error_m,
            "travel_time": result.travel_time_s,
            "plan_time": result.plan_time_s,
            "max_lateral_error": result.max_lateral_error_m,
            "min_braking_margin": result.min_braking_margin_m,
            "steps": result.steps,
            "step_cpu_median": result.step_cpu_median_s,
            "step_cpu_p99": result.step_cpu_p99_s,
            "brake_overrides": result.brake_overrides,
            "warnings": list(result.warnings),
            "safety": self.limits.model.to_dict(),
            "true_min_braking_margin": result.true_min_braking_margin_m,
            "track_steps": result.track_steps,
            "monitor_bound_steps": result.monitor_bound_steps,
            "monitor_bound_share": result.monitor_bound_share,
            "time_lost": [dataclasses.asdict(x) for x in result.time_lost],
        }
