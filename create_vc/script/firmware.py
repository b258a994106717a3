"""What a Create 1 does with a script: the firmware model the compiler predicts and refines with.

A Drive sets each wheel's target by the shared Drive → wheel-speed rule (firmware_protocol.kinematics,
the rule the simulator uses); each firmware tick (robot_spec's 15 ms period) the wheels slew toward
their targets at ``FirmwareModel.accel_mps2``, the body moves on the exact arc of the mean wheel
travel, and a wait is checked after the motion, so it ends on the first tick at or past its target.
The small firmware facts the compiler derives from this (spin overshoot, settle time, the lead of a
change of radius) live here too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from firmware_protocol import kinematics
from firmware_protocol.command_parser import CommandParser, UnknownOpcode
from firmware_protocol.commands import RADIUS_STRAIGHT
from firmware_protocol.models import Model
from firmware_protocol.opcodes import Opcode
from firmware_protocol.robot_spec import robot_spec

#: The Create 1's facts (axle, wheel limit, radius limit, firmware tick).
CREATE1 = robot_spec(Model.CREATE1)
_WHEEL_BASE_MM = CREATE1.wheel_base_m * 1000.0


@dataclass(frozen=True)
class FirmwareModel:
    """What the compiler assumes about the robot's own speed control (per wheel, m/s²; tick in s).

    ``accel_mps2`` is the nominal rate: it places each final stop and predicts spin overshoot and
    step durations. ``decel_bound_mps2`` is the lowest deceleration the robot is assumed to reach:
    it places the step-downs, so a slower firmware can only brake earlier than needed, never later.
    ``tick_s`` is the firmware's update period: a wait notices its target up to one tick late.
    """

    accel_mps2: float = robot_spec(Model.CREATE1).wheel_accel_mps2
    decel_bound_mps2: float = 0.5
    tick_s: float = CREATE1.stream_period_s

    def __post_init__(self) -> None:
        if not (
            self.accel_mps2 > 0.0 and 0.0 < self.decel_bound_mps2 <= self.accel_mps2 and self.tick_s > 0.0
        ):
            raise ValueError("firmware model needs 0 < decel_bound <= accel and a positive tick")

    def slowest(self) -> FirmwareModel:
        """The same firmware with its wheels at the slowest assumed rate (accel = decel_bound)."""
        return FirmwareModel(self.decel_bound_mps2, self.decel_bound_mps2, self.tick_s)


def drive_targets(velocity_mm_s: int, radius_mm: int) -> tuple[float, float]:
    """Wheel speed targets (left, right) m/s of a Drive command, by the shared kinematics rule."""
    left, right = kinematics.wheel_speeds(
        velocity_mm_s / 1000.0, radius_mm, _WHEEL_BASE_MM, CREATE1.max_wheel_speed_mps
    )
    return left, right


def spin_overshoot_rad(wheel_speed_mps: float, fw: FirmwareModel) -> float:
    """Heading still turned after the wait ends: half a tick at full rate plus each wheel's stop ramp."""
    rate = 2.0 * wheel_speed_mps / CREATE1.wheel_base_m
    stop_travel = wheel_speed_mps**2 / (2.0 * fw.accel_mps2)
    return rate * 0.5 * fw.tick_s + 2.0 * stop_travel / CREATE1.wheel_base_m


def settle_tenths(speed_mps: float, fw: FirmwareModel) -> int:
    """Wait Time (tenths) for the wheels to stop from ``speed_mps`` at the slowest assumed rate."""
    return max(1, math.ceil((speed_mps / fw.decel_bound_mps2 + 2.0 * fw.tick_s) * 10.0 - 1e-9))


#: A drive piece as the lead computation sees it: (speed m/s, radius mm or None straight, s0, s1).
DrivePiece = tuple[float, int | None, float, float]


def transition_lead_m(before: DrivePiece, after: DrivePiece, fw: FirmwareModel) -> float:
    """How early (m) to command a change of radius: half the distance the wheels take to reach it.

    The wheels ramp to the new speeds at the firmware's rate, so the curvature changes over a stretch
    rather than at a point; starting the change half that stretch early centres it on the planned
    junction and keeps the heading after an arc right (a symmetric ramp in, a symmetric ramp out).
    """
    if before[1] == after[1]:
        return 0.0
    lb, rb = drive_targets(round(before[0] * 1000.0), before[1] if before[1] is not None else RADIUS_STRAIGHT)
    la, ra = drive_targets(round(after[0] * 1000.0), after[1] if after[1] is not None else RADIUS_STRAIGHT)
    ramp_s = max(abs(la - lb), abs(ra - rb)) / fw.accel_mps2
    return 0.5 * ramp_s * 0.5 * (before[0] + after[0])


class Engine:
    """The firmware model: wheels slew at ``accel`` per tick toward the Drive's targets, waits tick.

    It follows the simulator (create_vc.sim.physics and firmware): each tick the wheel speeds move
    toward their targets, the body moves on the exact arc of the mean wheel travel, and a wait is
    checked after the motion, so it ends on the first tick at or past its target.
    """

    def __init__(
        self, start: tuple[float, float, float], firmware: FirmwareModel, record: bool = True
    ) -> None:
        self.dt = firmware.tick_s
        self.dv = firmware.accel_mps2 * firmware.tick_s
        self.x, self.y, self.th = start
        self.left = self.right = self.target_left = self.target_right = 0.0
        self.t = 0.0
        self.rows: list[tuple[float, float, float, float, float]] | None = (
            [(0.0, self.x, self.y, self.th, 0.0)] if record else None
        )

    def copy(self) -> Engine:
        """A copy of the state that records no timeline (for trial replays)."""
        other = object.__new__(Engine)
        other.__dict__.update(self.__dict__)
        other.rows = None
        return other

    def tick(self) -> tuple[float, float]:
        """Advance one tick; (distance, heading change) moved."""
        old_l, old_r = self.left, self.right
        dv = self.dv
        tl, tr = self.target_left, self.target_right
        self.left = tl if abs(tl - old_l) <= dv else old_l + math.copysign(dv, tl - old_l)
        self.right = tr if abs(tr - old_r) <= dv else old_r + math.copysign(dv, tr - old_r)
        dl, dr = 0.5 * (old_l + self.left) * self.dt, 0.5 * (old_r + self.right) * self.dt
        d, dth = 0.5 * (dl + dr), (dr - dl) / CREATE1.wheel_base_m
        self.x += d * math.cos(self.th + 0.5 * dth)
        self.y += d * math.sin(self.th + 0.5 * dth)
        self.th += dth
        self.t += self.dt
        if self.rows is not None:
            self.rows.append((self.t, self.x, self.y, self.th, 0.5 * (self.left + self.right)))
        return d, dth

    def command(self, opcode: int, data: bytes, max_time_s: float = 600.0) -> float:
        """Run one command; returns the distance (m) moved while it ran (waits only)."""
        moved = 0.0
        if opcode == Opcode.DRIVE:
            v = int.from_bytes(data[0:2], "big", signed=True)
            r = int.from_bytes(data[2:4], "big", signed=True)
            self.target_left, self.target_right = drive_targets(v, r)
        elif opcode == Opcode.DRIVE_DIRECT:
            # Each wheel's velocity is its own argument, in −500..500 mm/s (both specs, opcode 145).
            lim = CREATE1.max_wheel_speed_mps
            right = int.from_bytes(data[0:2], "big", signed=True) / 1000.0
            left = int.from_bytes(data[2:4], "big", signed=True) / 1000.0
            self.target_right, self.target_left = max(-lim, min(lim, right)), max(-lim, min(lim, left))
        elif opcode == Opcode.WAIT_DISTANCE:
            target = abs(int.from_bytes(data, "big", signed=True)) / 1000.0
            while abs(moved) < target - 1e-12 and self.t < max_time_s:
                moved += self.tick()[0]
        elif opcode == Opcode.WAIT_ANGLE:
            target = abs(math.radians(int.from_bytes(data, "big", signed=True)))
            turned = 0.0
            while abs(turned) < target - 1e-12 and self.t < max_time_s:
                d, dth = self.tick()
                moved += d
                turned += dth
        elif opcode == Opcode.WAIT_TIME:
            end = self.t + data[0] / 10.0
            while self.t < end - 1e-9:
                moved += self.tick()[0]
        # Safe, Wait Event and the rest do not move the robot in this model.
        return moved

    def run(self, raw: bytes, max_time_s: float = 600.0) -> float:
        """Run a run of whole commands; the distance moved meanwhile."""
        moved = 0.0
        for cmd in CommandParser(Model.CREATE1).feed(raw):
            if not isinstance(cmd, UnknownOpcode):
                moved += self.command(cmd.opcode, cmd.data, max_time_s)
        return moved

    def settle(self, max_time_s: float = 5.0) -> float:
        """Tick until both wheels have reached their targets; the distance moved meanwhile."""
        moved = 0.0
        end = self.t + max_time_s
        while (self.left != self.target_left or self.right != self.target_right) and self.t < end:
            moved += self.tick()[0]
        return moved
