"""SI -> firmware conversion for Drive / Drive Direct: golden bytes, special radii, clamping."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.driver.motion import STOP, drive_command, drive_direct_command, spin_command


def test_golden_straight_backward() -> None:
    # docs/oi_notes.md §2.2 worked example: -300 mm/s straight is 137 254 212 128 0.
    cmd = drive_command(-0.3, math.inf)
    assert cmd.encode() == bytes([137, 254, 212, 128, 0])
    assert (cmd.velocity_mm_s, cmd.radius_mm, cmd.clamped) == (-300, 32768, False)
    assert drive_command(-0.3, -math.inf).encode() == bytes([137, 254, 212, 128, 0])


def test_golden_spin_clockwise() -> None:
    # docs/oi_notes.md §2.2: a spin at 41 mm/s clockwise is 137 0 41 255 255.
    assert spin_command(-0.041).encode() == bytes([137, 0, 41, 255, 255])
    assert spin_command(0.041).encode() == bytes([137, 0, 41, 0, 1])


def test_arc_left_and_right() -> None:
    assert drive_command(0.2, 0.5).encode() == bytes([137, 0, 200, 1, 244])
    assert drive_command(0.2, -0.5).encode() == bytes([137, 0, 200, 0xFE, 0x0C])


def test_radius_beyond_two_metres_keeps_sign_and_is_not_straight() -> None:
    left = drive_command(0.2, 5.0)
    right = drive_command(0.2, -1e9)
    assert (left.radius_mm, left.clamped) == (2000, True)
    assert (right.radius_mm, right.clamped) == (-2000, True)
    assert drive_command(0.2, 2.0).radius_mm == 2000 and not drive_command(0.2, 2.0).clamped


def test_tiny_radius_is_refused_and_near_spin_codes_are_avoided() -> None:
    with pytest.raises(ValueError, match="spin"):
        drive_command(0.1, 0.0)
    with pytest.raises(ValueError, match="spin"):
        drive_command(0.1, -0.0009)
    # 1.2 mm rounds to 1 mm, the spin-CCW code: it must go out as a 2 mm arc instead.
    assert drive_command(0.1, 0.0012).radius_mm == 2
    assert drive_command(0.1, -0.0012).radius_mm == -2


def test_speed_clamped_to_firmware_limit() -> None:
    fast = drive_command(0.9, math.inf)
    assert (fast.velocity_mm_s, fast.clamped) == (500, True)
    assert drive_command(-math.inf, -math.inf).velocity_mm_s == -500
    # On a 1 m arc the outer wheel limits: on the default (widest, 258 mm) axle it runs at v(1000 + 129)/1000,
    # so v <= 500/1.129 = 442.9 -> -442 mm/s; on Create 2's 235 mm axle 500/1.1175 = 447.4 -> -447.
    assert drive_command(-math.inf, 1.0).velocity_mm_s == -442
    assert drive_command(-math.inf, 1.0, wheel_base_m=0.235).velocity_mm_s == -447
    assert spin_command(-2.0).encode() == bytes([137, 1, 244, 255, 255])


def test_nan_is_refused() -> None:
    with pytest.raises(ValueError):
        drive_command(math.nan, 1.0)
    with pytest.raises(ValueError):
        drive_command(0.1, math.nan)
    with pytest.raises(ValueError):
        drive_direct_command(0.1, math.nan)


def test_drive_direct_right_wheel_first() -> None:
    cmd = drive_direct_command(left_mps=-0.1, right_mps=0.25)
    assert cmd.encode() == bytes([145, 0, 250, 0xFF, 0x9C])
    assert drive_direct_command(0.6, -0.7).encode() == bytes([145, 0xFE, 0x0C, 1, 244])
    assert STOP.encode() == bytes([145, 0, 0, 0, 0])


def test_wheel_speeds_of_commands() -> None:
    base = 0.235
    assert spin_command(0.1).wheel_speeds_mps(base) == (-0.1, 0.1)
    assert spin_command(-0.1).wheel_speeds_mps(base) == (0.1, -0.1)
    left, right = drive_command(0.2, 0.5).wheel_speeds_mps(base)
    assert left == pytest.approx(0.2 * (0.5 - base / 2) / 0.5)
    assert right == pytest.approx(0.2 * (0.5 + base / 2) / 0.5)
    assert drive_direct_command(0.1, 0.3).wheel_speeds_mps(base) == (0.1, 0.3)


@settings(max_examples=300, deadline=None)
@given(
    speed=st.floats(-2.0, 2.0, allow_nan=False),
    radius=st.one_of(
        st.floats(0.001, 100.0), st.floats(-100.0, -0.001), st.sampled_from([math.inf, -math.inf])
    ),
)
def test_drive_always_encodes_a_legal_command(speed: float, radius: float) -> None:
    cmd = drive_command(speed, radius)
    data = cmd.encode()  # the codec's range checks would raise on an illegal value
    assert len(data) == 5 and data[0] == 137
    assert cmd.velocity_mm_s is not None and cmd.radius_mm is not None
    assert abs(cmd.velocity_mm_s) <= 500
    if math.isinf(radius):
        assert cmd.radius_mm == 32768
    else:
        assert 2 <= abs(cmd.radius_mm) <= 2000
        assert math.copysign(1, cmd.radius_mm) == math.copysign(1, radius)
        if abs(radius) <= 2.0:
            assert abs(cmd.radius_mm - radius * 1000) <= 1.0


@settings(max_examples=300, deadline=None)
@given(
    speed=st.floats(-2.0, 2.0, allow_nan=False),
    radius=st.one_of(st.floats(0.001, 100.0), st.floats(-100.0, -0.001)),
    wheel_base=st.sampled_from([None, 0.235, 0.258]),
)
def test_drive_never_asks_the_outer_wheel_beyond_the_limit(
    speed: float, radius: float, wheel_base: float | None
) -> None:
    cmd = drive_command(speed, radius, wheel_base)
    assert cmd.velocity_mm_s is not None and cmd.radius_mm is not None
    axle_mm = 1000.0 * (wheel_base or 0.258)  # default: the widest model's axle (Create 1)
    # the outer wheel, from the sent integers: |v| (|R| + b/2) / |R|
    outer = abs(cmd.velocity_mm_s) * (abs(cmd.radius_mm) + axle_mm / 2) / abs(cmd.radius_mm)
    assert outer <= 500.0 + 1e-9
    asked = min(abs(round(speed * 1000)), 500)
    if abs(cmd.velocity_mm_s) < asked:  # lowered: clamped, and only to the last whole mm/s that fits
        assert cmd.clamped
        assert (abs(cmd.velocity_mm_s) + 1) * (abs(cmd.radius_mm) + axle_mm / 2) / abs(cmd.radius_mm) > 500.0
    assert abs(cmd.velocity_mm_s) <= asked
    assert cmd.velocity_mm_s == 0 or math.copysign(1, cmd.velocity_mm_s) == math.copysign(1, speed)
