"""Drive(velocity, radius) ↔ wheel speeds for a differential drive, with the firmware's limits.

One function per direction, used by the driver (what it sends), the executive (what it expects the
robot to obey), the script compiler (what a script makes the robot do) and the simulator (what the
firmware does). Both specs define the Drive radius from the turn centre to the robot's centre, the
velocity as the mean of the two wheels, and special radii for straight and for turning in place
(docs/oi_notes.md §2.2); for a spin each wheel turns at |velocity| (libcreate's reading of the Roomba
400 code).

What the firmware does when a Drive asks an outer wheel for more than 500 mm/s is not in either spec
(the C2 spec only warns that "some arcs cannot be driven exactly"). ``wheel_speeds`` scales both wheels
by the same factor, which keeps the radius: the assumption the simulator makes, documented in
docs/oi_notes.md. The driver never relies on it, since it never sends such a Drive (it lowers the
velocity to keep both wheels within the limit, see ``limit_drive``), so whichever rule the firmware
follows, what it obeys is what was planned.
"""

from __future__ import annotations

import math

from firmware_protocol.commands import (
    RADIUS_SPIN_CCW,
    RADIUS_SPIN_CW,
    RADIUS_STRAIGHT,
    RADIUS_STRAIGHT_ALT,
)

_STRAIGHT = (RADIUS_STRAIGHT, RADIUS_STRAIGHT_ALT, -RADIUS_STRAIGHT)


def is_straight(radius_mm: int) -> bool:
    """True for the Drive radii that mean "straight" (0x8000, 0x7FFF, -32768)."""
    return radius_mm in _STRAIGHT


def requested_wheel_speeds(velocity: float, radius_mm: float, wheel_base_mm: float) -> tuple[float, float]:
    """(left, right) wheel speeds a Drive asks for, in the velocity's unit, before any limit.

    Straight radii give equal wheels; +1 / −1 turn in place counter-clockwise / clockwise with each
    wheel at |velocity|; any other radius R keeps the mean at ``velocity``: v(R ∓ b/2)/R.
    """
    if is_straight(int(radius_mm)) or radius_mm == 0:
        return velocity, velocity
    if radius_mm == RADIUS_SPIN_CCW:
        return -velocity, velocity
    if radius_mm == RADIUS_SPIN_CW:
        return velocity, -velocity
    half = wheel_base_mm / 2.0
    return velocity * (radius_mm - half) / radius_mm, velocity * (radius_mm + half) / radius_mm


def saturate(left: float, right: float, limit: float) -> tuple[float, float]:
    """Scale both wheels by one factor so that neither exceeds ``limit`` (keeps the turn radius)."""
    peak = max(abs(left), abs(right))
    if peak <= limit or peak == 0.0:
        return left, right
    k = limit / peak
    return left * k, right * k


def wheel_speeds(
    velocity: float, radius_mm: float, wheel_base_mm: float, limit: float
) -> tuple[float, float]:
    """(left, right) wheel speeds the firmware drives for a Drive, within ±``limit`` (see module doc)."""
    left, right = requested_wheel_speeds(velocity, radius_mm, wheel_base_mm)
    return saturate(left, right, limit)


def drive_from_wheels(left: float, right: float, wheel_base: float) -> tuple[float, float]:
    """(velocity, radius) of a Drive that asks for these wheel speeds; radius is ±inf for straight.

    The inverse of ``requested_wheel_speeds``: v = (L + R)/2 and R = (b/2)(L + R)/(R − L); a turn in
    place (L = −R) has radius 0. Units follow the arguments.
    """
    velocity = 0.5 * (left + right)
    diff = right - left
    if diff == 0.0:
        return velocity, math.inf
    return velocity, 0.5 * wheel_base * (left + right) / diff


def outer_wheel_factor(radius: float, wheel_base: float) -> float:
    """Outer wheel speed / centre speed on an arc of ``radius``: 1 + (b/2)/|R| (1 for straight)."""
    if math.isinf(radius) or radius == 0.0:
        return 1.0 if math.isinf(radius) else math.inf
    return 1.0 + 0.5 * wheel_base / abs(radius)


def limit_drive(velocity: float, radius: float, wheel_base: float, limit: float) -> float:
    """The largest |velocity| ≤ |``velocity``| (sign kept) whose outer wheel stays within ``limit``."""
    cap = limit / outer_wheel_factor(radius, wheel_base)
    return math.copysign(min(abs(velocity), cap), velocity)
