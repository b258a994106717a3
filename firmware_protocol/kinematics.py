"""Drive(velocity, radius) ↔ wheel speeds for a differential drive, with the firmware's limits.

One function per direction, used by the driver (what it sends and expects), the executive (what it
expects the robot to obey), the script compiler (what a script makes the robot do) and the simulator
(what the firmware does). Both specs define the Drive radius from the turn centre to the robot's centre,
the velocity as the mean of the two wheels, and special radii for straight (0x8000, 0x7FFF) and for
turning in place (+1 / −1); for a spin each wheel turns at |velocity| (docs/oi_notes.md §2.2; libcreate's
reading). Worked numbers are pinned in tests/protocol/test_kinematics.py.

A Drive whose outer wheel would exceed 500 mm/s (say 400 mm/s on a 300 mm radius: 557 mm/s outside).
What the specs say: only that the velocity (the wheels' mean) is limited to ±500 mm/s and the radius to
±2000 mm; the C2 spec adds that some arcs "cannot be driven exactly" (full speed on a large radius),
without saying how the firmware gives way. What peer clients do: libcreate's ``driveRadius`` and
pycreate2's ``drive_turn`` bound the velocity and the radius each on its own and send whatever arc
results, so they leave the choice to the firmware; libcreate's ``drive(v, ω)`` (used by create_autonomy)
goes through Drive Direct and clamps each wheel on its own, which keeps the faster wheel at the limit but
changes the radius. The issue threads of libcreate, create_autonomy and pycreate2 hold no measurement
of the Drive case; the nearest is about another robot (yujinrobot/kobuki#230): the Kobuki's firmware,
whose speed/radius command imitates the Create's, is said by its maintainers to threshold the fast wheel
when the radius cannot be driven. So the Create firmware's rule is unknown, and two readings are
plausible: scale both wheels by one factor (radius kept, speed lowered) or clamp the outer wheel alone
(the inner wheel as asked, so the radius changes).

Chosen rule: ``wheel_speeds`` scales both wheels by one factor (``saturate``), which keeps the radius.
It is what the simulator does, and the one reading under which a Drive still follows the planned path.
Nothing safety-relevant rests on it: the driver never sends such a Drive (``drive_command`` lowers the
velocity with ``limit_drive`` until the outer wheel fits, keeps the radius and marks the command
clamped), so whichever rule the firmware follows, what it obeys is what was planned.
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
    """Scale both wheels by one factor so that neither exceeds ``limit`` (keeps the turn radius).

    The faster wheel comes out at exactly ``limit`` (its speed · limit / its speed), so a caller that
    truncates to whole mm/s gets the limit itself, not one below.
    """
    peak = max(abs(left), abs(right))
    if peak <= limit or peak == 0.0:
        return left, right
    if not math.isfinite(peak):
        return 0.0, 0.0
    return left * limit / peak, right * limit / peak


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


def curvature_wheel_speeds(velocity: float, curvature: float, wheel_base: float) -> tuple[float, float]:
    """(left, right) wheel speeds for a mean ``velocity`` on a path of ``curvature`` (1/radius, + left).

    The same geometry as ``requested_wheel_speeds`` in the form a tracking loop uses: v(1 ∓ κ·b/2), with
    κ = 0 straight and no special codes. Units: velocity's, and curvature in 1/(wheel_base's unit).
    """
    half = 0.5 * wheel_base
    return velocity * (1.0 - curvature * half), velocity * (1.0 + curvature * half)


def curvature_from_wheels(left: float, right: float, wheel_base: float) -> float:
    """The path curvature (1/radius, + left) two wheel speeds drive: (R − L)/(b · mean); needs mean ≠ 0."""
    mean = 0.5 * (left + right)
    return (right - left) / (wheel_base * mean)


def max_speed_on_curvature(curvature: float, wheel_base: float, limit: float) -> float:
    """The fastest mean speed on a path of ``curvature`` whose outer wheel stays within ``limit``."""
    return limit / (1.0 + abs(curvature) * (0.5 * wheel_base))
