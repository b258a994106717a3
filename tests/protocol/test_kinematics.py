"""Drive <-> wheel speeds: golden numbers worked by hand, and properties of the one conversion.

The worked numbers follow the specs' definition (docs/oi_notes.md §2.2): the radius runs from the turn
centre to the robot's centre, the velocity is the wheels' mean, so on a radius R with axle b the wheels run at
v(R - b/2)/R and v(R + b/2)/R. The saturation rule (both wheels scaled by one factor) is the module's
documented assumption; the driver never relies on it (see tests/driver/test_driver_motion.py).
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_protocol import kinematics
from firmware_protocol.robot_spec import robot_spec

C2_AXLE_MM = 235.0
C1_AXLE_MM = 258.0


def test_arc_wheel_speeds_worked_by_hand() -> None:
    # 200 mm/s on R = 500 mm, axle 235 mm (half 117.5):
    # left 200 * 382.5 / 500 = 153, right 200 * 617.5 / 500 = 247.
    assert kinematics.requested_wheel_speeds(200, 500, C2_AXLE_MM) == pytest.approx((153.0, 247.0))
    # R = -500 curves right: the same speeds, mirrored.
    assert kinematics.requested_wheel_speeds(200, -500, C2_AXLE_MM) == pytest.approx((247.0, 153.0))
    # Backward (-200 mm/s) round the same centre: both negative, the right wheel still the outer one.
    assert kinematics.requested_wheel_speeds(-200, 500, C2_AXLE_MM) == pytest.approx((-153.0, -247.0))
    # Create 1's 258 mm axle (half 129): 200 * 371 / 500 = 148.4 and 200 * 629 / 500 = 251.6.
    assert kinematics.requested_wheel_speeds(200, 500, C1_AXLE_MM) == pytest.approx((148.4, 251.6))
    # R = b/2 = 117.5 mm pivots on the left wheel: left 0, right 2 * 100 = 200.
    assert kinematics.requested_wheel_speeds(100, 117.5, C2_AXLE_MM) == pytest.approx((0.0, 200.0))
    # Inside the axle (R = 50 mm) the inner wheel runs backward: 100 * (50 - 117.5) / 50 = -135, right 335.
    assert kinematics.requested_wheel_speeds(100, 50, C2_AXLE_MM) == pytest.approx((-135.0, 335.0))


def test_spin_codes_turn_each_wheel_at_the_velocity() -> None:
    # +1 turns counter-clockwise (left back, right forward), -1 clockwise; each wheel at |velocity|.
    assert kinematics.requested_wheel_speeds(100, 1, C2_AXLE_MM) == (-100, 100)
    assert kinematics.requested_wheel_speeds(100, -1, C2_AXLE_MM) == (100, -100)
    assert kinematics.requested_wheel_speeds(-100, 1, C2_AXLE_MM) == (100, -100)  # negative reverses
    # The axle does not matter for a spin.
    assert kinematics.requested_wheel_speeds(100, 1, C1_AXLE_MM) == (-100, 100)


@pytest.mark.parametrize("code", [32768, 32767, -32768, 0])
def test_straight_codes_give_equal_wheels(code: int) -> None:
    # 0x8000 (32768, or -32768 read as signed), 0x7FFF and 0 (undefined; every driver's stop) are straight.
    assert kinematics.is_straight(code) or code == 0
    assert kinematics.requested_wheel_speeds(-300, code, C2_AXLE_MM) == (-300, -300)


def test_saturation_keeps_the_radius_and_puts_the_outer_wheel_at_the_limit() -> None:
    # 400 mm/s on R = 300 mm, axle 235: asks left 400 * 182.5 / 300 = 243.33,
    # right 400 * 417.5 / 300 = 556.67.
    left, right = kinematics.requested_wheel_speeds(400, 300, C2_AXLE_MM)
    assert (left, right) == pytest.approx((243.333333, 556.666667))
    # Scaled by 500 / 556.67: right exactly 500, left 500 * 182.5 / 417.5 = 218.56; the mean drops to 359.28.
    left, right = kinematics.wheel_speeds(400, 300, C2_AXLE_MM, 500)
    assert right == 500.0
    assert left == pytest.approx(218.562874)
    assert kinematics.drive_from_wheels(left, right, C2_AXLE_MM) == pytest.approx((359.281437, 300.0))
    # Within the limit nothing changes; a spin above the limit is cut to +-500 on both wheels.
    assert kinematics.wheel_speeds(200, 500, C2_AXLE_MM, 500) == pytest.approx((153.0, 247.0))
    assert kinematics.wheel_speeds(600, -1, C2_AXLE_MM, 500) == (500.0, -500.0)


def test_limit_drive_lowers_the_velocity_to_fit_the_outer_wheel() -> None:
    # Outer wheel / centre on R = 0.3 m, axle 0.235 m: 1 + 0.1175 / 0.3 = 1.391667.
    assert kinematics.outer_wheel_factor(0.3, 0.235) == pytest.approx(1.391667, abs=1e-6)
    assert kinematics.outer_wheel_factor(math.inf, 0.235) == 1.0
    # So at most 0.5 / 1.391667 = 0.359281 m/s there; the sign is kept; slower requests pass unchanged.
    assert kinematics.limit_drive(0.4, 0.3, 0.235, 0.5) == pytest.approx(0.359281, abs=1e-6)
    assert kinematics.limit_drive(-0.4, -0.3, 0.235, 0.5) == pytest.approx(-0.359281, abs=1e-6)
    assert kinematics.limit_drive(0.2, 0.3, 0.235, 0.5) == 0.2
    # The largest arc, R = 2 m: 0.5 / (1 + 0.1175 / 2) = 0.472255 m/s.
    assert kinematics.limit_drive(0.5, 2.0, 0.235, 0.5) == pytest.approx(0.472255, abs=1e-6)
    # The curvature form gives the same cap.
    assert kinematics.max_speed_on_curvature(1 / 0.3, 0.235, 0.5) == pytest.approx(0.359281, abs=1e-6)


def test_curvature_form_matches_the_radius_form() -> None:
    # kappa = 2 /m is R = 0.5 m: 0.2 * (1 -+ 2 * 0.1175) = 0.153 and 0.247, as the Drive above.
    assert kinematics.curvature_wheel_speeds(0.2, 2.0, 0.235) == pytest.approx((0.153, 0.247))
    assert kinematics.curvature_wheel_speeds(0.2, 0.0, 0.235) == (0.2, 0.2)
    assert kinematics.curvature_from_wheels(0.153, 0.247, 0.235) == pytest.approx(2.0)


def test_robot_spec_axles_are_the_documented_ones() -> None:
    assert robot_spec("create2").wheel_base_m * 1000 == pytest.approx(C2_AXLE_MM)
    assert robot_spec("create1").wheel_base_m * 1000 == pytest.approx(C1_AXLE_MM)
    assert robot_spec("create2").max_wheel_speed_mps == 0.5 == robot_spec("create1").max_wheel_speed_mps


_VELOCITY = st.floats(-500.0, 500.0, allow_nan=False).filter(lambda v: abs(v) > 1e-3)
_RADIUS = st.one_of(st.floats(2.0, 2000.0), st.floats(-2000.0, -2.0))
_AXLE = st.sampled_from([C1_AXLE_MM, C2_AXLE_MM])


@settings(max_examples=400, deadline=None)
@given(velocity=_VELOCITY, radius=_RADIUS, axle=_AXLE)
def test_drive_from_wheels_inverts_requested_wheel_speeds(
    velocity: float, radius: float, axle: float
) -> None:
    left, right = kinematics.requested_wheel_speeds(velocity, radius, axle)
    back_velocity, back_radius = kinematics.drive_from_wheels(left, right, axle)
    assert back_velocity == pytest.approx(velocity, rel=1e-9, abs=1e-9)
    assert back_radius == pytest.approx(radius, rel=1e-7)
    # and the mean of the wheels is the velocity, their difference v * b / R
    assert (left + right) / 2 == pytest.approx(velocity, rel=1e-9, abs=1e-9)
    assert right - left == pytest.approx(velocity * axle / radius, rel=1e-9, abs=1e-9)


@settings(max_examples=400, deadline=None)
@given(
    left=st.floats(-3000.0, 3000.0, allow_nan=False),
    right=st.floats(-3000.0, 3000.0, allow_nan=False),
    limit=st.floats(1.0, 1000.0),
)
def test_saturate_keeps_the_ratio_and_the_limit(left: float, right: float, limit: float) -> None:
    out_left, out_right = kinematics.saturate(left, right, limit)
    peak = max(abs(left), abs(right))
    assert max(abs(out_left), abs(out_right)) <= limit * (1 + 1e-12)
    # one factor for both wheels: the cross product vanishes, signs are kept
    assert out_left * right == pytest.approx(out_right * left, rel=1e-9, abs=1e-9)
    assert math.copysign(1, out_left) == math.copysign(1, left) or out_left == 0
    assert math.copysign(1, out_right) == math.copysign(1, right) or out_right == 0
    if peak <= limit:
        assert (out_left, out_right) == (left, right)
    else:
        assert max(abs(out_left), abs(out_right)) == pytest.approx(limit, rel=1e-12)


@settings(max_examples=300, deadline=None)
@given(
    velocity=st.floats(0.0, 0.5),
    radius=st.one_of(st.floats(0.002, 2.0), st.floats(-2.0, -0.002)),
    axle=_AXLE,
)
def test_limit_drive_keeps_the_outer_wheel_within_the_limit(
    velocity: float, radius: float, axle: float
) -> None:
    axle_m = axle / 1000.0
    capped = kinematics.limit_drive(velocity, radius, axle_m, 0.5)
    left, right = kinematics.requested_wheel_speeds(capped, radius * 1000.0, axle)
    assert max(abs(left), abs(right)) <= 0.5 * (1 + 1e-12)
    assert 0.0 <= capped <= velocity
    if capped < velocity:  # lowered only as far as needed: the outer wheel is then at the limit
        assert max(abs(left), abs(right)) == pytest.approx(0.5, rel=1e-9)
