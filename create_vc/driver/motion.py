"""SI motion requests -> the exact Drive (137) / Drive Direct (145) values the firmware accepts.

The firmware takes integers: wheel speeds -500..500 mm/s and turn radii -2000..2000 mm plus special
codes (0x8000 straight, +1 spin counter-clockwise, -1 spin clockwise; docs/oi_notes.md §2.2). These pure
functions round to the nearest millimetre, clamp to those limits and say whether they clamped, so
callers can log exactly what was sent. A Drive arc never asks its outer wheel for more than the wheel
limit: its velocity is lowered (toward zero, the radius kept) until it fits, so what the robot drives
does not depend on the firmware's unspecified rule for such arcs (firmware_protocol/kinematics.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from firmware_protocol import commands, kinematics
from firmware_protocol.models import Model
from firmware_protocol.opcodes import Opcode
from firmware_protocol.robot_spec import MAX_WHEEL_SPEED_MPS, robot_spec

MAX_SPEED_MPS = MAX_WHEEL_SPEED_MPS
MAX_RADIUS_M = commands.MAX_RADIUS_MM / 1000.0
#: The axle drive_command() limits an arc's outer wheel on when the caller names none: the widest
#: model's (Create 1, 258 mm), so the outer wheel stays within the limit on either robot.
WIDEST_WHEEL_BASE_M = max(robot_spec(model).wheel_base_m for model in Model)
#: Smallest turn radius drive() accepts; anything tighter is a spin (use spin()).
MIN_RADIUS_M = 0.001
#: Smallest |radius_mm| sent for an arc: +-1 are the firmware's spin codes, so 1 mm arcs go out as 2 mm.
_MIN_ARC_MM = 2


@dataclass(frozen=True)
class DriveCommand:
    """One motion command as sent: the opcode and its firmware integers.

    Drive (137) fills ``velocity_mm_s`` and ``radius_mm`` (radius 32768 = straight, +-1 = spin);
    Drive Direct (145) fills ``right_mm_s`` and ``left_mm_s``. ``clamped`` is True when a request was
    beyond the firmware's limits and was cut to them.
    """

    opcode: int
    velocity_mm_s: int | None = None
    radius_mm: int | None = None
    right_mm_s: int | None = None
    left_mm_s: int | None = None
    clamped: bool = False

    def encode(self) -> bytes:
        """The command's bytes on the wire."""
        if self.opcode == Opcode.DRIVE:
            assert self.velocity_mm_s is not None and self.radius_mm is not None
            return commands.drive(self.velocity_mm_s, self.radius_mm)
        assert self.right_mm_s is not None and self.left_mm_s is not None
        return commands.drive_direct(self.right_mm_s, self.left_mm_s)

    def wheel_speeds_mps(self, wheel_base_m: float) -> tuple[float, float]:
        """(left, right) wheel speeds in m/s this command asks for, on an axle of ``wheel_base_m``.

        ``kinematics.requested_wheel_speeds``: an arc keeps the mean at ``velocity`` (docs/oi_notes.md §2.2),
        a spin turns each wheel at ``velocity``. Values beyond 0.5 m/s are what the geometry asks for
        (drive_command never builds such an arc on the axle it was given; a hand-made command may be).
        """
        if self.opcode == Opcode.DRIVE_DIRECT:
            assert self.right_mm_s is not None and self.left_mm_s is not None
            return self.left_mm_s / 1000.0, self.right_mm_s / 1000.0
        assert self.velocity_mm_s is not None and self.radius_mm is not None
        return kinematics.requested_wheel_speeds(
            self.velocity_mm_s / 1000.0, self.radius_mm, wheel_base_m * 1000.0
        )


def _finite(name: str, value: float) -> float:
    value = float(value)
    if math.isnan(value):
        raise ValueError(f"{name} must be a number, got NaN")
    return value


def speed_to_mm_s(speed_mps: float, name: str = "speed_mps") -> tuple[int, bool]:
    """A speed in m/s as whole mm/s clamped to +-500 (the firmware's limit); (value, clamped)."""
    speed = _finite(name, speed_mps)
    mm = round(speed * 1000.0) if math.isfinite(speed) else int(math.copysign(10**6, speed))
    limit = commands.MAX_WHEEL_SPEED_MM_S
    clamped_mm = int(max(-limit, min(limit, mm)))
    return clamped_mm, clamped_mm != mm


def drive_command(speed_mps: float, radius_m: float, wheel_base_m: float | None = None) -> DriveCommand:
    """Drive (137) on an arc: mean speed ``speed_mps``, turn centre ``radius_m`` to the left (< 0: right).

    - ``radius_m = +-math.inf`` drives straight (radius code 0x8000).
    - ``|radius_m| > 2 m`` is sent as +-2000 mm, keeping its sign: only infinity is straight, so a radius
      growing past 2 m never jumps from a gentle arc to straight and back (``clamped`` is set).
    - ``|radius_m| < 1 mm`` is refused (ValueError): that is a spin, use :func:`spin_command`. Radii that
      round to +-1 mm go out as +-2 mm, since +-1 are the firmware's spin codes.
    - Speed is rounded to mm/s and clamped to +-0.5 m/s; negative drives backward around the same centre.
    - On an arc the speed is then lowered, toward zero to whole mm/s, until the outer wheel on an axle of
      ``wheel_base_m`` (default: the widest model's) is within 0.5 m/s (``kinematics.limit_drive``); the
      radius is kept and ``clamped`` is set. So a tight arc is driven slower, never wider.
    """
    velocity, clamped = speed_to_mm_s(speed_mps)
    radius_m = _finite("radius_m", radius_m)
    if math.isinf(radius_m):
        return DriveCommand(
            Opcode.DRIVE, velocity_mm_s=velocity, radius_mm=commands.RADIUS_STRAIGHT, clamped=clamped
        )
    if abs(radius_m) < MIN_RADIUS_M:
        raise ValueError(f"radius_m {radius_m!r} is below 1 mm; use spin() to turn in place")
    radius_mm = round(radius_m * 1000.0)
    if abs(radius_mm) > commands.MAX_RADIUS_MM:
        radius_mm = int(math.copysign(commands.MAX_RADIUS_MM, radius_m))
        clamped = True
    elif abs(radius_mm) < _MIN_ARC_MM:
        radius_mm = int(math.copysign(_MIN_ARC_MM, radius_m))
    base_m = WIDEST_WHEEL_BASE_M if wheel_base_m is None else _finite("wheel_base_m", wheel_base_m)
    base_mm = 1000.0 * base_m
    fitted = _outer_wheel_fit(velocity, radius_mm, base_mm)
    return DriveCommand(
        Opcode.DRIVE, velocity_mm_s=fitted, radius_mm=radius_mm, clamped=clamped or fitted != velocity
    )


def _outer_wheel_fit(velocity_mm_s: int, radius_mm: int, wheel_base_mm: float) -> int:
    """The whole mm/s nearest ``velocity_mm_s`` (toward zero) whose outer wheel on the arc is within 500."""
    cap = kinematics.limit_drive(velocity_mm_s, radius_mm, wheel_base_mm, commands.MAX_WHEEL_SPEED_MM_S)
    if abs(cap) >= abs(velocity_mm_s):
        return velocity_mm_s
    return int(math.copysign(math.floor(abs(cap)), velocity_mm_s))


def spin_command(speed_mps: float) -> DriveCommand:
    """Drive (137) turning in place: each wheel at ``|speed_mps|`` (clamped to 0.5 m/s); positive = CCW."""
    speed = _finite("speed_mps", speed_mps)
    velocity, clamped = speed_to_mm_s(abs(speed))
    radius = commands.RADIUS_SPIN_CW if speed < 0 else commands.RADIUS_SPIN_CCW
    return DriveCommand(Opcode.DRIVE, velocity_mm_s=velocity, radius_mm=radius, clamped=clamped)


def drive_direct_command(left_mps: float, right_mps: float) -> DriveCommand:
    """Drive Direct (145): each wheel's speed rounded to mm/s and clamped to +-0.5 m/s independently."""
    left, clamped_left = speed_to_mm_s(left_mps, "left_mps")
    right, clamped_right = speed_to_mm_s(right_mps, "right_mps")
    return DriveCommand(
        Opcode.DRIVE_DIRECT, right_mm_s=right, left_mm_s=left, clamped=clamped_left or clamped_right
    )


#: The command that stops both wheels: Drive Direct 0, 0 (145 0 0 0 0), unambiguous on both models.
STOP = DriveCommand(Opcode.DRIVE_DIRECT, right_mm_s=0, left_mm_s=0)
