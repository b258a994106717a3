"""`create-vc upload`: compile a mission or plan into a Create 1 OI script, store it, verify it, play it."""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import Any, Literal, Optional

import typer

from create_vc.cli.app import app
from create_vc.cli.robot_option import ROBOT_HELP
from create_vc.cli.signals import stops_on_signals
from create_vc.errors import DeviceError, InputError
from firmware_protocol.models import Model
from firmware_protocol.robot_spec import robot_spec

#: OI scripts are a Create 1 feature: its ports open at the Create 1's power-on rate.
_CREATE1_BAUD = robot_spec(Model.CREATE1).default_baud

#: The wheel acceleration the robot is assumed to have (robot_spec: the simulator uses the same default).
SIM_MOTOR_ACCEL_MPS2 = robot_spec(Model.CREATE1).wheel_accel_mps2


def _turn_sweeps_deg(plan: Any) -> list[float]:
    from create_vc.planner.trajectory import TurnInPlace

    return [math.degrees(abs(g.sweep_rad)) for g in plan.segments if isinstance(g, TurnInPlace)]


def script_remarks(compiled: Any, input_plan: Any) -> dict[int, str]:
    """Plain-words remarks for script rows that look wrong at first sight, by body offset: a Drive from
    rest (the firmware ramps, not the script) and a Wait Angle that differs from the plan's turn."""
    import struct

    compiled_turns = _turn_sweeps_deg(compiled.plan)
    input_turns = _turn_sweeps_deg(input_plan)
    remarks: dict[int, str] = {}
    speed = 0
    turn = 0
    for offset, raw, _text in compiled.annotated():
        if raw[0] == 137 and len(raw) == 5:  # Drive: velocity, radius (signed 16-bit, big-endian)
            velocity, radius = struct.unpack(">hh", bytes(raw[1:5]))
            if speed == 0 and velocity != 0 and radius not in (1, -1):
                remarks[offset] = "from rest: the wheels ramp to it at the firmware's own rate"
            speed = velocity
        elif raw[0] == 145 and len(raw) == 5:  # Drive Direct (a calibrated robot): right, left mm/s
            right, left = struct.unpack(">hh", bytes(raw[1:5]))
            velocity = (right + left) // 2
            if speed == 0 and velocity != 0 and right * left > 0:
                remarks[offset] = "from rest: the wheels ramp to it at the firmware's own rate"
            speed = velocity
        elif raw[0] == 157 and len(raw) == 3 and turn < len(compiled_turns):  # Wait Angle ends a turn
            (wait,) = struct.unpack(">h", bytes(raw[1:3]))
            sweep = compiled_turns[turn]
            text = f"ends the turn in place of {sweep:.1f} deg"
            if turn < len(input_turns) and abs(input_turns[turn] - sweep) >= 0.5:
                text += (
                    f"; the plan turns {input_turns[turn]:.1f} deg, the script's fitted path "
                    "(see the note below) starts in another direction"
                )
            if abs(wait) < sweep - 0.5:
                text += "; the wait ends early because the robot turns on while its wheels stop"
            elif abs(wait) < sweep:
                text += "; whole degrees, rounded down"
            remarks[offset] = text
            turn += 1
    return remarks


def _print_script(compiled: Any, input_plan: Any, firmware_accel_mps2: float) -> None:
    from create_vc.script import SCRIPT_CAPACITY_BYTES

    typer.echo(f"script: {compiled.size_bytes} of {SCRIPT_CAPACITY_BYTES} bytes")
    typer.echo("offset  bytes                 meaning")
    remarks = script_remarks(compiled, input_plan)
    for offset, raw, text in compiled.annotated():
        remark = f"  ({remarks[offset]})" if offset in remarks else ""
        typer.echo(f"{offset:6d}  {' '.join(str(b) for b in raw):<20}  {text}{remark}")
    robot = compiled.mission.robot
    typer.echo(
        f"speeds: a script cannot ramp like the plan (accel {robot.accel_mps2:g}, decel {robot.decel_mps2:g} "
        f"m/s²): each Drive changes the target at once and the wheels follow at the firmware's own rate "
        f"(assumed {firmware_accel_mps2:g} m/s², --firmware-accel); so the steps stay below the plan's "
        "speeds except on the ramps from and to rest, and the braking margin below is checked on that motion"
    )


#: What a script's waits mean for the Safe-mode reflexes (C1 OI spec, Wait Time/Distance/Angle/Event:
#: until the wait ends the robot "does not change its state, nor does it react to any inputs, serial or
#: otherwise"; no driver or user report says the cliff and wheel-drop reflexes still act then).
WAIT_SAFETY_NOTE = (
    "safety: while the script waits (nearly all of its run) the Create 1 reacts to no input, so assume "
    "its cliff and wheel-drop reflexes do not act and a bump does not stop it: it can drive off a ledge "
    "its map does not show; run it only where walls stand between the robot and every drop"
)


def _print_summary(compiled: Any) -> None:
    x, y, h = compiled.start_pose
    p = compiled.predicted
    gx, gy = compiled.goal
    slow = compiled.slow_firmware.end_pose
    typer.echo(
        f"start: place the robot at x={x:.3f} m, y={y:.3f} m, heading {math.degrees(h):.1f} deg "
        "(the script has no localisation: it assumes exactly this pose)"
    )
    typer.echo(
        f"time: plan {compiled.plan_time_s:.2f} s, script {p.duration_s:.2f} s predicted "
        f"({compiled.time_cost_s:+.2f} s)"
    )
    typer.echo(
        f"predicted end: ({p.end_pose[0]:.3f}, {p.end_pose[1]:.3f}), "
        f"{math.hypot(p.end_pose[0] - gx, p.end_pose[1] - gy) * 100:.1f} cm from the goal; with the slowest "
        f"assumed firmware: {math.hypot(slow[0] - gx, slow[1] - gy) * 100:.1f} cm"
    )
    slow_margin = compiled.slow_firmware.min_braking_margin_m
    typer.echo(
        f"braking margin c(q) - d(v) along the predicted path: {p.min_braking_margin_m * 100:.1f} cm, "
        "checked at every 15 ms tick (the compiler refuses a script below 0); "
        f"with the slowest assumed firmware: {slow_margin * 100:.1f} cm"
    )
    if slow_margin < 0.0:
        typer.echo(
            "warning: if the robot's wheels accelerate slower than --firmware-accel, its path strays and "
            "the braking margin goes negative; measure the rate and pass it with --firmware-accel"
        )
    for note in compiled.notes:
        typer.echo(f"note: {note}")
    typer.echo(WAIT_SAFETY_NOTE)


def _sim_port(mission: Any, start: tuple[float, float, float], realtime: bool, extra: str = "") -> Any:
    """A simulated Create 1 on the mission's world, started at the script's start pose; ``extra``: more
    createsim:// switches (a robot profile's wheels and motors)."""
    import serial
    import yaml

    from create_vc.mission import mission_to_dict

    fd, path = tempfile.mkstemp(prefix="create-vc-upload-", suffix=".yaml")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as stream:
            yaml.safe_dump(mission_to_dict(mission), stream)
        x, y, h = start
        # wait_reflexes=0: the spec read literally, as the README assumes (reflexes may not act in a wait).
        url = (
            f"createsim://?model=create1&mission={path}&start={x!r},{y!r},{math.degrees(h)!r}&wait_reflexes=0"
        )
        if realtime:
            url += "&clock=realtime"
        if extra:
            url += "&" + extra
        try:
            port = serial.serial_for_url(url, baudrate=_CREATE1_BAUD, timeout=0.1)
        except (serial.SerialException, ValueError) as error:
            raise InputError(f"--sim: {error}") from None
    finally:
        os.unlink(path)
    port.name = "the simulator (createsim://, create1)"  # messages must not name the deleted temp file
    return port


def _open_device(device: str, baud: int | None) -> Any:
    """The device opened (before anything is printed), with the driver's one error text for every command."""
    import serial

    from create_vc.driver.transport import OPEN_ERRORS, open_failure

    try:
        return serial.serial_for_url(device, baudrate=baud or _CREATE1_BAUD, timeout=0.1)
    except OPEN_ERRORS as error:
        raise DeviceError(f"cannot open {device}: {open_failure(error)}") from None


@app.command()
@stops_on_signals(what="the upload was abandoned; the robot was stopped and left in Passive unless playing")
def upload(
    mission_or_plan: Path = typer.Argument(  # noqa: B008
        ..., metavar="MISSION_OR_PLAN", help="Mission YAML (planned first) or plan JSON (used as is)."
    ),
    port: str | None = typer.Option(None, "--port", metavar="DEVICE", help="Serial device of the Create 1."),  # noqa: UP007, UP045
    sim: bool = typer.Option(False, "--sim", help="Upload to a simulated Create 1 on the mission's world."),
    play: bool = typer.Option(
        False, "--play", help="Start the script after verifying it (Play Script, 153)."
    ),
    dry_run: bool = typer.Option(False, "--dry-run", help="Compile and print the script; no device."),
    model: Literal["create1", "create2"] | None = typer.Option(
        None, "--model", help="Robot model: only create1 stores scripts (default: the mission's)."
    ),  # noqa: UP007, UP045
    firmware_accel: Optional[float] = typer.Option(  # noqa: UP007, UP045
        None,
        "--firmware-accel",
        metavar="M/S²",
        help="The robot's own wheel acceleration, m/s² (default: the robot spec's, 1.0).",
    ),
    delay: float = typer.Option(
        0.0, "--delay", metavar="S", help="Seconds (up to 25.5) the script waits before moving."
    ),
    on_button: bool = typer.Option(False, "--on-button", help="The script waits for the Play button first."),
    cost: Literal["exact", "paper"] = typer.Option(
        "exact", "--cost", help="Route cost when planning a mission."
    ),
    baud: Optional[int] = typer.Option(  # noqa: UP007, UP045
        None,
        "--baud",
        metavar="BPS",
        help="Serial rate (default 57600, searching 19200 and 115200 if it gets no answer).",
    ),
    no_wake: bool = typer.Option(False, "--no-wake", help="Send no BRC wake pulse (RTS/DTR) on connect."),
    no_drops: bool = typer.Option(
        False,
        "--no-drops",
        help="Confirm walls stand between the robot and every drop (stairs, ledges, table edges): "
        "needed with --port, since a waiting script ignores the cliff sensors.",
    ),
    robot: Optional[str] = typer.Option(  # noqa: UP007, UP045
        None, "--robot", metavar="ROBOT.yaml", help=ROBOT_HELP + " Its motor accel sets --firmware-accel."
    ),
) -> None:
    """Store a mission as an OI script in a Create 1 (plan on a laptop, upload, unplug, press play)."""
    from create_vc.cli.run import load_run_input
    from create_vc.script import FirmwareModel, ScriptOptions, compile_plan, upload_script
    from create_vc.script.firmware import WheelMap

    if model is not None and model not in ("create1", "create2"):
        raise InputError(f"--model: expected create1 or create2, got {model!r}")
    if dry_run and (port is not None or sim or play):
        raise InputError("--dry-run prints the script only: drop --port, --sim and --play")
    if not dry_run and (port is None) == (not sim):
        raise InputError("give exactly one of --port DEVICE, --sim or --dry-run")
    if not 0.0 <= delay <= 25.5:
        raise InputError(f"--delay: must be between 0 and 25.5 s, got {delay}")
    if port is not None and not no_drops:
        # The spec's Wait (see WAIT_SAFETY_NOTE): nothing on the robot stops a script at a drop, and a
        # mission file cannot say where drops are, so the person placing the robot must confirm it.
        raise InputError(
            f"upload --port {port}: a Create 1 ignores its cliff and wheel-drop sensors while a script "
            "waits (its spec), so the script could drive off a ledge; pass --no-drops once walls stand "
            "between the robot and every drop (stairs, ledges, table edges), or use create-vc run"
        )
    profile = None
    if robot is not None:
        from create_vc.cli.robot_option import load_robot

        profile = load_robot(robot, model or "create1")
    plan = load_run_input(mission_or_plan, cost=cost, profile=profile).plan
    robot_model = model or plan.mission.robot.model
    if robot_model != "create1":
        raise InputError(
            f"{mission_or_plan}: the robot is a {robot_model}: only the Create 1 stores OI scripts; "
            "drive it with `create-vc run` instead"
        )
    if model == "create1" and plan.mission.robot.model != "create1":
        from dataclasses import replace

        plan = replace(
            plan, mission=replace(plan.mission, robot=replace(plan.mission.robot, model="create1"))
        )
    measured = profile.motor_accel_mps2 if profile is not None else None
    accel = firmware_accel if firmware_accel is not None else (measured or SIM_MOTOR_ACCEL_MPS2)
    # A profile's wheels: the script drives each wheel's encoder speed and waits for the encoder counts
    # that mean the planned ground travel (script.firmware.WheelMap), as the firmware counts nominal wheels.
    wheels = (
        WheelMap(profile.wheel_scale_left, profile.wheel_scale_right, profile.wheel_base_m)
        if profile is not None
        else None
    )
    try:
        firmware = FirmwareModel.for_motors(accel, wheels)
    except ValueError as error:
        raise InputError(f"--firmware-accel: {error}") from None
    options = ScriptOptions(firmware=firmware, start_delay_s=delay, wait_for_play_button=on_button)
    compiled = compile_plan(plan, options)
    if dry_run:
        _print_script(compiled, plan, accel)
        _print_summary(compiled)
        return
    device = "createsim" if sim else str(port)
    robot_opts = profile.sim_opts() if profile is not None else ""
    if sim:
        serial_port = _sim_port(compiled.mission, compiled.start_pose, False, robot_opts)
    else:
        serial_port = _open_device(device, baud)
    _print_script(compiled, plan, accel)
    _print_summary(compiled)
    try:
        result = upload_script(serial_port, compiled.body, play=play, baud=baud, wake=not no_wake, warn=_warn)
        typer.echo(
            f"uploaded to {device}: {len(result.stored)} bytes stored, read back with Show Script: identical"
        )
        if not play:
            typer.echo("not started: send Play Script (153) or run again with --play")
            return
        typer.echo(
            "playing: the robot now drives on its own; a bump does not stop it, and while the script waits "
            "(nearly all of its run) the Create 1 may ignore its own cliff and wheel-drop sensors (its spec: "
            "a waiting robot reacts to no input), so keep it away from stairs and ledges and stand by to "
            "catch it"
        )
        if sim:
            _report_sim(serial_port, compiled)
    finally:
        try:
            serial_port.close()
        except Exception:  # noqa: BLE001 - closing a port that already failed must not hide the error
            pass


def _warn(message: str) -> None:
    typer.echo(f"create-vc: warning: {message}", err=True)


def _report_sim(serial_port: Any, compiled: Any) -> None:
    """Let the simulated robot play the script (no host bytes) and report where it really ended."""
    from create_vc.script import simulated_outcome

    outcome = simulated_outcome(serial_port, compiled)
    gx, gy = compiled.goal
    typer.echo(
        f"simulated: the robot stopped at ({outcome.x_m:.3f}, {outcome.y_m:.3f}) "
        f"after {outcome.duration_s:.2f} s, "
        f"{math.hypot(outcome.x_m - gx, outcome.y_m - gy) * 100:.1f} cm from the goal"
        + (" (it touched an obstacle)" if outcome.touched else "")
    )
