"""The compiler's firmware model against hand-worked numbers and against the simulated Create 1.

The model (create_vc.script.firmware) must turn a Drive into the wheel speeds the simulator drives,
by the one shared rule of firmware_protocol.kinematics (both wheels scaled by one factor when the outer
one would exceed 500 mm/s, which keeps the radius), and its replay must land where the simulator's
robot lands when the motors' rate is the one assumed.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from create_vc.script.firmware import CREATE1, Engine, FirmwareModel, drive_targets
from firmware_protocol import commands
from tests.support.sim import open_sim

HALF_TRACK_MM = 129.0  # the Create 1's 258 mm axle (libcreate), halved


def test_a_drive_within_the_limit_asks_for_the_textbook_wheel_speeds() -> None:
    # Drive(200 mm/s, 500 mm): inner 200·(500−129)/500 = 148.4, outer 200·(500+129)/500 = 251.6 mm/s.
    left, right = drive_targets(200, 500)
    assert left == pytest.approx(0.1484, abs=1e-12) and right == pytest.approx(0.2516, abs=1e-12)
    left, right = drive_targets(-200, -500)  # backwards on a right-hand arc: mirror image
    assert left == pytest.approx(-0.2516, abs=1e-12) and right == pytest.approx(-0.1484, abs=1e-12)
    assert drive_targets(300, commands.RADIUS_STRAIGHT) == (0.3, 0.3)
    assert drive_targets(300, commands.RADIUS_STRAIGHT_ALT) == (0.3, 0.3)
    assert drive_targets(50, commands.RADIUS_SPIN_CCW) == (-0.05, 0.05)
    assert drive_targets(50, commands.RADIUS_SPIN_CW) == (0.05, -0.05)


def test_a_drive_over_the_limit_scales_both_wheels_and_keeps_the_radius() -> None:
    # Drive(500, 300): asked 285 and 715 mm/s; the outer wheel is held at 500, the inner scaled by 500/715.
    left, right = drive_targets(500, 300)
    assert right == pytest.approx(0.5, abs=1e-12)
    assert left == pytest.approx(0.285 * 500.0 / 715.0, abs=1e-12)
    radius_mm = HALF_TRACK_MM * (left + right) / (right - left)
    assert radius_mm == pytest.approx(300.0, abs=1e-9)  # a per-wheel clamp would give 129·785/215 = 471 mm
    assert max(abs(v) for v in drive_targets(500, 130)) == pytest.approx(0.5, abs=1e-12)


@pytest.mark.parametrize(
    ("velocity_mm_s", "radius_mm"),
    [
        (250, commands.RADIUS_STRAIGHT),
        (-180, commands.RADIUS_STRAIGHT),
        (300, 600),
        (-300, -450),
        (70, commands.RADIUS_SPIN_CW),
        (40, commands.RADIUS_SPIN_CCW),
        (500, 300),  # outer wheel asked for 715 mm/s
        (450, -200),  # outer wheel asked for 740 mm/s
        (400, 2000),
    ],
)
def test_the_model_drives_the_wheels_the_simulator_drives(velocity_mm_s: int, radius_mm: int) -> None:
    """Drive sent to the simulated Create 1 (Safe mode): its true wheel speeds once settled = the model's."""
    port = open_sim("create1")
    try:
        port.write(commands.start() + commands.safe() + commands.drive(velocity_mm_s, radius_mm))
        port.clock.sleep(1.0)  # 1 s at 1.5 m/s² reaches any target from rest
        truth = port.sim.truth
    finally:
        port.close()
    left, right = drive_targets(velocity_mm_s, radius_mm)
    assert truth.left_mps == pytest.approx(left, abs=1e-9)
    assert truth.right_mps == pytest.approx(right, abs=1e-9)


def test_the_model_replays_a_script_where_the_simulator_ends() -> None:
    """An arc, a spin and a line played on the simulator land where the model's replay lands (< 1 mm)."""
    body = (
        commands.safe()
        + commands.drive(300, 400)
        + commands.wait_distance(500)
        + commands.spin(60, clockwise=True)
        + commands.wait_angle(-60)
        + commands.drive_straight(250)
        + commands.wait_distance(400)
        + commands.drive_straight(0)
    )
    from create_vc.script.upload import upload_script

    port = open_sim("create1", start="2.0,2.0,0.0", accel=1.5)  # the motors the replay below models
    try:
        upload_script(port, body, play=True)
        port.clock.sleep(10.0)
        truth = port.sim.truth
    finally:
        port.close()
    engine = Engine((2.0, 2.0, 0.0), FirmwareModel(accel_mps2=1.5, decel_bound_mps2=0.5))
    engine.run(body)
    engine.settle()
    assert math.hypot(truth.x_m - engine.x, truth.y_m - engine.y) < 0.001
    assert abs(math.remainder(truth.heading_rad - engine.th, 2 * math.pi)) < math.radians(0.05)
    assert truth.left_mps == 0.0 and truth.right_mps == 0.0


def test_the_model_uses_the_robot_facts() -> None:
    assert CREATE1.wheel_base_m == pytest.approx(2 * HALF_TRACK_MM / 1000.0)
    assert FirmwareModel().tick_s == CREATE1.stream_period_s == pytest.approx(0.015)


@given(
    st.integers(min_value=-500, max_value=500),
    st.sampled_from([None, 1, -1, 300, -300, 1000, -2000, 2000]),
)
def test_nominal_wheels_send_the_plain_drive(velocity_mm_s: int, radius_mm: int | None) -> None:
    """Without a profile a script's Drive is byte for byte the Drive (137) it always was."""
    expected = commands.drive(velocity_mm_s, commands.RADIUS_STRAIGHT if radius_mm is None else radius_mm)
    assert FirmwareModel().wheels.drive(velocity_mm_s, radius_mm) == expected


def test_calibrated_wheels_drive_straight_on_the_simulated_robot() -> None:
    """Drive Direct at each wheel's encoder speed keeps a robot with unequal wheels straight, and the
    Wait Distance of ``distance_factor`` ends at the planned ground length (the simulator's truth)."""
    from create_vc.script.upload import upload_script

    fw = FirmwareModel(scale_left=1.03, scale_right=0.98, wheel_base_m=0.265)
    wait_mm = round(1500 * fw.wheels.distance_factor(None))
    wheels = {"scale_left": 1.03, "scale_right": 0.98, "base_scale": 0.265 / CREATE1.wheel_base_m}
    port = open_sim("create1", start="2.0,2.0,0.0", accel=1.0, **wheels)
    try:
        drive = fw.wheels.drive(250, None) + commands.wait_distance(wait_mm)
        body = commands.safe() + drive + commands.drive_straight(0)
        upload_script(port, body, play=True)
        port.clock.sleep(10.0)
        truth = port.sim.truth
    finally:
        port.close()
    x0, y0, h0 = 2.0, 2.0, 0.0
    coast = 0.25**2 / (2 * 1.0)  # the wheels stop at the motors' 1 m/s² after the wait ends
    assert math.hypot(truth.x_m - x0, truth.y_m - y0) == pytest.approx(1.5 + coast, abs=0.008)
    assert abs(truth.heading_rad - h0) < 0.01  # nominal Drive straight would turn 1.5·0.05/0.265 = 0.28 rad
