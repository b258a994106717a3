"""Byte layout of a Create 1 script: the header, one ``Step`` (Drive + wait) per speed step, spins, stops.

A motion step is a Drive (137, 5 bytes) held until a Wait Distance (156), Wait Angle (157) or Wait
Time (155) completes (3 or 2 bytes), so 8 bytes per step. Every command is built by
firmware_protocol.commands, which checks its ranges.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

from create_vc.errors import PlanningError
from create_vc.planner.trajectory import LineSegment, TurnInPlace
from create_vc.script.envelope import Leg, drive_radius_mm
from create_vc.script.firmware import (
    CREATE1,
    DrivePiece,
    FirmwareModel,
    settle_tenths,
    spin_overshoot_rad,
    transition_lead_m,
)
from create_vc.script.options import ScriptOptions
from create_vc.script.pieces import Item
from create_vc.script.staircase import Stair
from firmware_protocol import commands, kinematics

#: Bytes per motion step: Drive (5) + one wait (3).
STEP_BYTES = 8
DRIVE_BYTES = 5
WAIT_TIME_BYTES = 2


@dataclass(frozen=True)
class Step:
    """One step of the script: a Drive held until its wait completes (or a settle pause).

    ``kind``: drive (line or arc), spin (turn in place), stop (Drive 0 and an optional settle wait).
    ``speed_mps`` is the commanded mean velocity (for a spin: each wheel's speed); ``radius_mm`` the
    Drive radius (None straight). ``wait`` names the wait and ``wait_value`` its argument as sent (mm,
    degrees or tenths of a second). ``s_start_m``/``s_end_m`` is the stretch of the plan it covers.
    """

    kind: Literal["drive", "spin", "stop"]
    speed_mps: float
    radius_mm: int | None
    wait: Literal["distance", "angle", "time"] | None
    wait_value: int
    s_start_m: float
    s_end_m: float
    raw: bytes


def header(options: ScriptOptions) -> bytes:
    """Safe, then the optional wait for the Play button and the start delay."""
    out = commands.safe()  # Drive does nothing in Passive: the script puts the robot in Safe itself
    if options.wait_for_play_button:
        out += commands.wait_event(int(commands.WaitEvent.PLAY_BUTTON))
    if options.start_delay_s > 0.0:
        tenths = round(options.start_delay_s * 10.0)
        if not 0 < tenths <= 255:
            raise PlanningError(f"start delay {options.start_delay_s} s: must be at most 25.5 s")
        out += commands.wait_time(tenths)
    return out


def fixed_bytes(items: Sequence[Item], head: bytes) -> tuple[int, int]:
    """(bytes outside the drive steps, number of drive segments) of a script for these items."""
    fixed = len(head)
    drive_count = 0
    for k, item in enumerate(items):
        if isinstance(item, TurnInPlace):
            if item.sweep_rad != 0.0:
                fixed += STEP_BYTES + DRIVE_BYTES + WAIT_TIME_BYTES  # spin, then stop and settle
            continue
        drive_count += len(item)
        fixed += DRIVE_BYTES  # the leg's stop
        if k < len(items) - 1:
            fixed += WAIT_TIME_BYTES  # settle before what follows the rest
    return fixed, drive_count


def max_drive_mm_s(velocity_mm_s: int, radius_mm: int | None, fw: FirmwareModel) -> int:
    """``velocity_mm_s`` lowered (whole mm/s) until the Drive's outer wheel is within the firmware limit
    (on a calibrated robot ``fw``: until each wheel's encoder speed is)."""
    if not fw.wheels.nominal:
        cap_mps = fw.wheels.max_velocity_mps(velocity_mm_s / 1000.0, radius_mm)
        return min(velocity_mm_s, math.floor(cap_mps * 1000.0 + 1e-9))
    if radius_mm is None:
        return velocity_mm_s
    cap = kinematics.limit_drive(
        float(velocity_mm_s),
        float(radius_mm),
        CREATE1.wheel_base_m * 1000.0,
        CREATE1.max_wheel_speed_mps * 1000.0,
    )
    return min(velocity_mm_s, math.floor(cap))


def spin_steps(turn: TurnInPlace, options: ScriptOptions) -> list[Step]:
    """Spin at the chosen wheel speed until the compensated angle, then stop and settle."""
    if turn.sweep_rad == 0.0:
        return []
    fw = options.firmware
    v_mm = round(options.spin_wheel_speed_mps * 1000.0)
    target = abs(turn.sweep_rad) - spin_overshoot_rad(v_mm / 1000.0, fw)
    # Wait Angle counts the firmware's angle (its encoders and axle), not the body's (WheelMap).
    deg = max(0, round(math.degrees(target) * fw.wheels.angle_factor()))
    ccw = turn.sweep_rad > 0.0
    signed_deg = deg if ccw else -deg
    radius = commands.RADIUS_SPIN_CCW if ccw else commands.RADIUS_SPIN_CW
    spin_raw = _spin_drive(v_mm, radius, fw) + commands.wait_angle(signed_deg)
    tenths = settle_tenths(v_mm / 1000.0, fw)
    stop_raw = commands.drive_straight(0) + commands.wait_time(tenths)
    return [
        Step("spin", v_mm / 1000.0, radius, "angle", signed_deg, math.nan, math.nan, spin_raw),
        Step("stop", 0.0, None, "time", tenths, math.nan, math.nan, stop_raw),
    ]


def leg_steps(
    leg: Leg, stairs: Sequence[Stair], allocation: Sequence[int], k0: int, fw: FirmwareModel
) -> list[Step]:
    """Drive steps of one leg from the allocated staircases (equal commands merged), then its stop."""
    pieces: list[DrivePiece] = []  # speed, radius_mm, s0, s1 (leg-local)
    for j, (seg, (a, _b)) in enumerate(zip(leg.segments, leg.bounds, strict=True)):
        stair = stairs[k0 + j]
        m = allocation[k0 + j]
        cuts, speeds = stair.cuts[m - 1], stair.speeds[m - 1]
        radius = None if isinstance(seg, LineSegment) else drive_radius_mm(seg)
        for c0, c1, u in zip(cuts[:-1], cuts[1:], speeds, strict=True):
            s0, s1 = float(leg.s[a + c0]), float(leg.s[a + c1])
            if pieces and pieces[-1][0] == u and pieces[-1][1] == radius:
                pieces[-1] = (u, radius, pieces[-1][2], s1)
            else:
                pieces.append((u, radius, s0, s1))
    out: list[Step] = []
    overshoot = 0.0  # how far (m) the previous wait is expected to end past its step's end
    lead = [0.0] + [transition_lead_m(pieces[k - 1], pieces[k], fw) for k in range(1, len(pieces))] + [0.0]
    for idx, (u, radius, s0, s1) in enumerate(pieces):
        # Never a Drive whose outer wheel is over the limit (the envelope's cap already keeps it there).
        u_mm = max_drive_mm_s(int(round(u * 1000.0)), radius, fw)
        # Wait Distance counts encoder travel: k of it per metre of ground on this radius (WheelMap).
        k = fw.wheels.distance_factor(radius)
        # A wait notices its target at the next firmware tick: about half a tick of travel late.
        late = 0.5 * u * fw.tick_s
        # The last step commands the stop early enough that coasting at the nominal rate ends at the rest.
        coast = u * u / (2.0 * fw.accel_mps2) if idx == len(pieces) - 1 else 0.0
        # Each change of curvature is commanded early by its lead, so the ramping wheels centre on it.
        goal_m = (s1 - s0) - overshoot - coast + lead[idx] - lead[idx + 1]  # travel wanted during this wait
        wait_mm = max(0, round((goal_m - late) * k * 1000.0))
        overshoot = wait_mm / (1000.0 * k) + late - goal_m
        drive_raw = fw.wheels.drive(u_mm, radius)
        out.append(
            Step(
                "drive",
                u_mm / 1000.0,
                radius,
                "distance",
                wait_mm,
                leg.s0_m + s0,
                leg.s0_m + s1,
                drive_raw + commands.wait_distance(wait_mm),
            )
        )
    end = out[-1].s_end_m
    out.append(Step("stop", 0.0, None, None, 0, end, end, commands.drive_straight(0)))
    return out


def settled_stop(stop: Step, top_speed_mps: float, fw: FirmwareModel) -> Step:
    """A leg's final stop with a settle wait, for when something follows the rest."""
    tenths = settle_tenths(top_speed_mps, fw)
    return Step(
        "stop", 0.0, None, "time", tenths, stop.s_start_m, stop.s_end_m, stop.raw + commands.wait_time(tenths)
    )


def _spin_drive(v_mm: int, radius_mm: int | None, fw: FirmwareModel) -> bytes:
    """A turn in place at ``v_mm`` per wheel: the spin Drive, or each wheel's encoder speed (WheelMap)."""
    if fw.wheels.nominal:
        return commands.spin(v_mm, clockwise=radius_mm == commands.RADIUS_SPIN_CW)
    return fw.wheels.drive(v_mm, radius_mm)


def step_bytes(step: Step, fw: FirmwareModel) -> bytes:
    """The command bytes of a step from its fields (its Drive for the robot ``fw``, then its wait)."""
    if step.kind == "spin":
        drive = _spin_drive(round(step.speed_mps * 1000.0), step.radius_mm, fw)
    elif step.kind == "stop":
        drive = commands.drive_straight(0)
    else:
        drive = fw.wheels.drive(round(step.speed_mps * 1000.0), step.radius_mm)
    if step.wait == "distance":
        return drive + commands.wait_distance(step.wait_value)
    if step.wait == "angle":
        return drive + commands.wait_angle(step.wait_value)
    if step.wait == "time":
        return drive + commands.wait_time(step.wait_value)
    return drive


def with_wait(step: Step, value: int, fw: FirmwareModel) -> Step:
    """The step with another wait argument (and its bytes rebuilt for the robot ``fw``)."""
    changed = replace(step, wait_value=value)
    return replace(changed, raw=step_bytes(changed, fw))
