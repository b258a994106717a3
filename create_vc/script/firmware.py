"""What a Create 1 does with a script: the firmware model the compiler predicts and refines with.

A Drive sets each wheel's target by the shared Drive → wheel-speed rule (firmware_protocol.kinematics,
the rule the simulator uses); each firmware tick (robot_spec's 15 ms period) the wheels slew toward
their targets at ``FirmwareModel.accel_mps2``, the body moves on the exact arc of the mean wheel
travel, and a wait is checked after the motion, so it ends on the first tick at or past its target.
The small firmware facts the compiler derives from this (spin overshoot, settle time, the lead of a
change of radius) live here too.

A calibrated robot (robot profile: wheel scales, effective axle) is modelled as the simulator models it
(create_vc.sim.physics): the firmware servos and counts its *encoder* travel with its nominal axle, and
the ground moves ``scale`` times each wheel's travel about the true axle. So a script for such a robot
drives by Drive Direct (145) with each wheel's encoder speed (ground speed / scale, the Drive radius rule
cannot name unequal wheels on a straight) and waits for the encoder distance and angle that mean the
planned ground travel (``WheelMap``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from firmware_protocol import commands, kinematics
from firmware_protocol.command_parser import CommandParser, UnknownOpcode
from firmware_protocol.commands import RADIUS_STRAIGHT
from firmware_protocol.models import Model
from firmware_protocol.opcodes import Opcode
from firmware_protocol.robot_spec import robot_spec

#: The Create 1's facts (axle, wheel limit, radius limit, firmware tick).
CREATE1 = robot_spec(Model.CREATE1)
_WHEEL_BASE_MM = CREATE1.wheel_base_m * 1000.0
#: The lowest wheel deceleration a script assumes by default (m/s²): it places the step-downs.
DECEL_BOUND_MPS2 = 0.5


@dataclass(frozen=True)
class FirmwareModel:
    """What the compiler assumes about the robot's own speed control (per wheel, m/s²; tick in s).

    ``accel_mps2`` is the nominal rate: it places each final stop and predicts spin overshoot and
    step durations. ``decel_bound_mps2`` is the lowest deceleration the robot is assumed to reach:
    it places the step-downs, so a slower firmware can only brake earlier than needed, never later.
    ``tick_s`` is the firmware's update period: a wait notices its target up to one tick late.
    """

    accel_mps2: float = robot_spec(Model.CREATE1).wheel_accel_mps2
    decel_bound_mps2: float = DECEL_BOUND_MPS2
    tick_s: float = CREATE1.stream_period_s
    #: The robot's calibrated wheels (robot profile): ground travel per encoder travel of each wheel.
    scale_left: float = 1.0
    scale_right: float = 1.0
    #: The robot's effective axle (m); the firmware itself counts angles with CREATE1.wheel_base_m.
    wheel_base_m: float = CREATE1.wheel_base_m

    def __post_init__(self) -> None:
        if not (
            self.accel_mps2 > 0.0 and 0.0 < self.decel_bound_mps2 <= self.accel_mps2 and self.tick_s > 0.0
        ):
            raise ValueError("firmware model needs 0 < decel_bound <= accel and a positive tick")
        if not (self.scale_left > 0.0 and self.scale_right > 0.0 and self.wheel_base_m > 0.0):
            raise ValueError("firmware model needs positive wheel scales and wheel base")

    @classmethod
    def for_motors(cls, accel_mps2: float, wheels: WheelMap | None = None) -> FirmwareModel:
        """The model for motors of ``accel_mps2`` (braking assumed no weaker than DECEL_BOUND_MPS2, nor
        than the motors) and, from a robot profile, its calibrated ``wheels``."""
        w = wheels or WheelMap()
        return cls(
            accel_mps2=accel_mps2,
            decel_bound_mps2=min(DECEL_BOUND_MPS2, accel_mps2),
            scale_left=w.scale_left,
            scale_right=w.scale_right,
            wheel_base_m=w.wheel_base_m,
        )

    def slowest(self) -> FirmwareModel:
        """The same firmware with its wheels at the slowest assumed rate (accel = decel_bound)."""
        return replace(self, accel_mps2=self.decel_bound_mps2)

    @property
    def wheels(self) -> WheelMap:
        """How this robot's ground motion maps to the firmware's encoder commands and counts."""
        return WheelMap(self.scale_left, self.scale_right, self.wheel_base_m)


@dataclass(frozen=True)
class WheelMap:
    """Ground motion ↔ the firmware's encoder view for a robot with calibrated wheels.

    ``scale_*`` is ground travel per encoder travel, ``wheel_base_m`` the true axle. Nominal wheels
    (scales 1, the spec's axle) map one to one, and then every command is the Drive (137) it was
    before calibration existed, byte for byte.
    """

    scale_left: float = 1.0
    scale_right: float = 1.0
    wheel_base_m: float = CREATE1.wheel_base_m

    @property
    def nominal(self) -> bool:
        return (
            self.scale_left == 1.0 and self.scale_right == 1.0 and self.wheel_base_m == CREATE1.wheel_base_m
        )

    def ground_wheels(self, velocity_mps: float, radius_mm: int | None) -> tuple[float, float]:
        """(left, right) ground wheel speeds (m/s) of mean ``velocity_mps`` on a Drive ``radius_mm``
        (None straight; ±1 spin), about the true axle, before any wheel limit."""
        radius = commands.RADIUS_STRAIGHT if radius_mm is None else radius_mm
        return kinematics.requested_wheel_speeds(velocity_mps, radius, self.wheel_base_m * 1000.0)

    def encoder_wheels(self, velocity_mps: float, radius_mm: int | None) -> tuple[float, float]:
        """(left, right) encoder speeds (m/s) the firmware must servo for that ground motion."""
        left, right = self.ground_wheels(velocity_mps, radius_mm)
        return left / self.scale_left, right / self.scale_right

    def max_velocity_mps(self, velocity_mps: float, radius_mm: int | None) -> float:
        """``velocity_mps`` lowered until both encoder speeds are within the firmware's wheel limit."""
        left, right = self.encoder_wheels(1.0, radius_mm)
        top = max(abs(left), abs(right))
        return min(velocity_mps, CREATE1.max_wheel_speed_mps / top) if top > 0.0 else velocity_mps

    def drive(self, velocity_mm_s: int, radius_mm: int | None) -> bytes:
        """The Drive for ``velocity_mm_s`` on ``radius_mm`` (None straight): Drive (137) on nominal
        wheels, else Drive Direct (145) with each wheel's encoder speed rounded to whole mm/s."""
        if self.nominal:
            return commands.drive(velocity_mm_s, commands.RADIUS_STRAIGHT if radius_mm is None else radius_mm)
        if velocity_mm_s == 0:
            return commands.drive_direct(0, 0)
        # Both wheels scaled by one factor past the limit, as the firmware's own Drive rule does.
        left, right = kinematics.saturate(
            *self.encoder_wheels(velocity_mm_s / 1000.0, radius_mm), CREATE1.max_wheel_speed_mps
        )
        return commands.drive_direct(round(right * 1000.0), round(left * 1000.0))

    def distance_factor(self, radius_mm: int | None) -> float:
        """Encoder distance the firmware's Wait Distance counts per metre of ground travel on this radius."""
        ground_l, ground_r = self.ground_wheels(1.0, radius_mm)
        enc_l, enc_r = ground_l / self.scale_left, ground_r / self.scale_right
        if ground_l + ground_r == 0.0:  # a spin: no mean travel to count
            return 1.0
        return (enc_l + enc_r) / (ground_l + ground_r)

    def angle_factor(self) -> float:
        """Firmware angle (its nominal axle) Wait Angle counts per radian the body turns in place."""
        half = 0.5 * self.wheel_base_m  # each wheel's ground travel per radian of a spin
        return (half / self.scale_right + half / self.scale_left) / CREATE1.wheel_base_m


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
        self.scale_left, self.scale_right = firmware.scale_left, firmware.scale_right
        self.base_m = firmware.wheel_base_m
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
        """Advance one tick; the (distance, heading change) the firmware counts (its encoders, its axle).

        Wheel speeds are encoder speeds; the body moves ``scale`` times each wheel's travel about the
        true axle (identical on nominal wheels).
        """
        old_l, old_r = self.left, self.right
        dv = self.dv
        tl, tr = self.target_left, self.target_right
        self.left = tl if abs(tl - old_l) <= dv else old_l + math.copysign(dv, tl - old_l)
        self.right = tr if abs(tr - old_r) <= dv else old_r + math.copysign(dv, tr - old_r)
        dl, dr = 0.5 * (old_l + self.left) * self.dt, 0.5 * (old_r + self.right) * self.dt
        d, dth = 0.5 * (dl + dr), (dr - dl) / CREATE1.wheel_base_m
        gl, gr = dl * self.scale_left, dr * self.scale_right
        gd, gth = 0.5 * (gl + gr), (gr - gl) / self.base_m
        self.x += gd * math.cos(self.th + 0.5 * gth)
        self.y += gd * math.sin(self.th + 0.5 * gth)
        self.th += gth
        self.t += self.dt
        if self.rows is not None:
            v = 0.5 * (self.left * self.scale_left + self.right * self.scale_right)
            self.rows.append((self.t, self.x, self.y, self.th, v))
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
