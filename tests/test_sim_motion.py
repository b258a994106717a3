"""Physics through the byte interface: raw Drive / Drive Direct bytes against the ground truth."""

from __future__ import annotations

import math

import pytest
from sim_support import heading_error_deg, open_sim, read_for, s16, wrap_delta

from firmware_protocol import StreamParser, geometry

START_SAFE = bytes([128, 131])
STOP = bytes([137, 0, 0, 0, 0])


def _drive_square(port, on_frames) -> None:
    """Four 1 m sides at 228 mm/s, each followed by a 90° left pivot about the left wheel.

    The pivot is Drive 57 mm/s on radius b/2, so the left wheel stands and the right one runs at
    114 mm/s (both on the Create 2 step grid: 8 and 4 × 28.5 mm/s). No wheel ever turns backward,
    which keeps Create 2's commanded-direction encoder counting exact. With symmetric motor ramps
    each wheel travels speed × command time, so the timing is exact up to the 15 ms tick.
    """
    b = geometry(port.sim.model).wheel_base_m
    radius_mm = round(b / 2 * 1000)
    straight = bytes([137, 0, 228, 0x80, 0x00])
    pivot = bytes([137, 0, 57]) + radius_mm.to_bytes(2, "big")
    for _ in range(4):
        pivot_s = b * (math.pi / 2) / 0.114
        for command, duration in ((straight, 1.0 / 0.228), (STOP, 0.6), (pivot, pivot_s), (STOP, 0.6)):
            port.write(command)
            on_frames(read_for(port, duration))


@pytest.mark.parametrize("model", ["create1", "create2"])
def test_square_with_raw_drive_bytes_matches_ground_truth(model: str) -> None:
    port = open_sim(model, remainder="keep")
    sim = port.sim
    ids = [43, 44] if model == "create2" else [19, 20]
    port.write(START_SAFE + bytes([148, 2, *ids]))
    parser = StreamParser(model, expected_ids=ids)
    odom = {"x": 0.0, "y": 0.0, "th": 0.0, "last": None}
    b = geometry(model).wheel_base_m
    mm_per_count = geometry(model).mm_per_count

    def integrate(data: bytes) -> None:
        for frame in parser.feed(data):
            if model == "create2":
                counts = (frame.values[43], frame.values[44])
                if odom["last"] is None:
                    odom["last"] = counts
                    continue
                left = wrap_delta(counts[0], odom["last"][0]) * mm_per_count / 1000.0
                right = wrap_delta(counts[1], odom["last"][1]) * mm_per_count / 1000.0
                odom["last"] = counts
                d, dth = (left + right) / 2.0, (right - left) / b
            else:
                d, dth = frame.values[19] / 1000.0, math.radians(frame.values[20])
            odom["x"] += d * math.cos(odom["th"] + dth / 2.0)
            odom["y"] += d * math.sin(odom["th"] + dth / 2.0)
            odom["th"] += dth

    _drive_square(port, integrate)
    truth = sim.truth
    # The truth closes the square: back at the start, facing the start heading.
    assert math.hypot(truth.x_m, truth.y_m) < 0.02
    assert heading_error_deg(truth.heading_rad, 0.0) < 1.0
    # The corners: each pivot about the left wheel shifts the centre by b/2 along both axes.
    xs = [t.x_m for t in sim.trace]
    ys = [t.y_m for t in sim.trace]
    b = geometry(model).wheel_base_m
    assert max(xs) == pytest.approx(1.0 + b / 2, abs=0.02) and max(ys) == pytest.approx(1.0 + b, abs=0.02)
    assert min(xs) == pytest.approx(-b / 2, abs=0.02) and min(ys) == pytest.approx(0.0, abs=0.01)
    # Odometry from the robot's own packets agrees with the ground truth (no gain error configured).
    assert math.hypot(odom["x"] - truth.x_m, odom["y"] - truth.y_m) < 0.01
    assert heading_error_deg(odom["th"], truth.heading_rad) < 1.0
    assert parser.stats.rejected == 0
    assert truth.mode == 2


def _settle(port, command: bytes, seconds: float = 1.0):
    port.write(command)
    read_for(port, seconds)
    return port.sim.truth


def test_drive_radius_semantics_create1() -> None:
    port = open_sim("create1")
    port.write(START_SAFE)
    b = geometry("create1").wheel_base_m
    # Positive radius, positive velocity: a left (CCW) arc, right wheel faster by (R + b/2)/(R - b/2).
    t = _settle(port, bytes([137, 0, 200, 0x01, 0xF4]))  # 200 mm/s, R = 500 mm
    assert t.right_mps == pytest.approx(0.2 * (0.5 + b / 2) / 0.5, abs=1e-3)
    assert t.left_mps == pytest.approx(0.2 * (0.5 - b / 2) / 0.5, abs=1e-3)
    # Negative radius curves right.
    t = _settle(port, bytes([137, 0, 200, 0xFE, 0x0C]))  # R = -500 mm
    assert t.left_mps > t.right_mps > 0
    # -1 spins clockwise with each wheel at the velocity; +1 counter-clockwise.
    t = _settle(port, bytes([137, 0, 100, 0xFF, 0xFF]))
    assert (t.left_mps, t.right_mps) == pytest.approx((0.1, -0.1))
    t = _settle(port, bytes([137, 0, 100, 0x00, 0x01]))
    assert (t.left_mps, t.right_mps) == pytest.approx((-0.1, 0.1))
    # 0x7FFF and 0x8000 are straight.
    for radius in (b"\x7f\xff", b"\x80\x00"):
        t = _settle(port, bytes([137, 0xFE, 0xD4]) + radius)  # -300 mm/s
        assert (t.left_mps, t.right_mps) == pytest.approx((-0.3, -0.3))
    # Velocity beyond 500 mm/s is clamped.
    t = _settle(port, bytes([137, 0x02, 0x58, 0x80, 0x00]))  # 600 mm/s
    assert (t.left_mps, t.right_mps) == pytest.approx((0.5, 0.5))
    # A radius beyond ±2000 mm is clamped to 2000 (PyRoombaAdapter's "straight" 2000 is a gentle arc).
    t_far = _settle(port, bytes([137, 0, 200, 0x75, 0x30]))  # R = 30000 mm
    t_2000 = _settle(port, bytes([137, 0, 200, 0x07, 0xD0]))
    assert (t_far.left_mps, t_far.right_mps) == pytest.approx((t_2000.left_mps, t_2000.right_mps))
    assert t_2000.right_mps > t_2000.left_mps
    # A tight radius at full speed keeps the radius and limits the faster wheel to 500 mm/s.
    t = _settle(port, bytes([137, 0x01, 0xF4, 0x00, 0xC8]))  # 500 mm/s, R = 200 mm
    assert t.right_mps == pytest.approx(0.5, abs=1e-3)
    assert t.left_mps / t.right_mps == pytest.approx((0.2 - b / 2) / (0.2 + b / 2), abs=1e-3)


def test_drive_direct_sends_right_wheel_first() -> None:
    port = open_sim("create1")
    port.write(START_SAFE)
    t = _settle(port, bytes([145, 0, 100, 0xFF, 0x9C]))  # right +100, left -100
    assert (t.left_mps, t.right_mps) == pytest.approx((-0.1, 0.1))
    assert t.heading_rad > 0.5  # turned counter-clockwise
    assert math.hypot(t.x_m, t.y_m) < 1e-3  # in place


def test_motor_acceleration_is_finite_and_configurable() -> None:
    port = open_sim("create1", accel=1.0)
    port.write(START_SAFE + bytes([145, 0x01, 0xF4, 0x01, 0xF4]))  # both wheels 500 mm/s
    read_for(port, 1.0)
    speeds = [t.left_mps for t in port.sim.trace]
    steps = [b - a for a, b in zip(speeds, speeds[1:], strict=False)]
    assert max(steps) == pytest.approx(1.0 * 0.015)  # never faster than accel × tick
    assert speeds[-1] == pytest.approx(0.5)
    first = next(i for i, v in enumerate(speeds) if v > 0)
    reach = next(i for i, v in enumerate(speeds) if v >= 0.5 - 1e-9) - first
    assert reach * 0.015 == pytest.approx(0.5, abs=0.02)  # 0.5 m/s at 1 m/s² takes 0.5 s


def test_create2_wheel_speeds_move_in_28_5_mm_steps_unless_switched_off() -> None:
    port = open_sim("create2")
    t = (port.write(START_SAFE), _settle(port, bytes([145, 0, 100, 0, 100])))[1]
    assert t.left_mps == pytest.approx(0.114)  # 100 mm/s -> nearest step 4 × 28.5
    port = open_sim("create2", steps=0)
    port.write(START_SAFE)
    assert _settle(port, bytes([145, 0, 100, 0, 100])).left_mps == pytest.approx(0.1)
    port = open_sim("create1", steps=1)
    port.write(START_SAFE)
    assert _settle(port, bytes([145, 0, 100, 0, 100])).left_mps == pytest.approx(0.114)


def test_gain_error_curves_the_path_while_encoders_read_straight() -> None:
    port = open_sim("create2", gain_left=1.05)
    port.write(START_SAFE)
    port.write(bytes([142, 101]))
    before = port.read(28)
    t = _settle(port, bytes([137, 0, 228, 0x80, 0]), 3.0)
    port.reset_input_buffer()
    port.write(bytes([142, 101]))
    after = port.read(28)
    left = wrap_delta(s16(after[0:2]), s16(before[0:2]))
    right = wrap_delta(s16(after[2:4]), s16(before[2:4]))
    assert abs(left - right) <= 1  # the encoders say straight
    assert t.heading_rad < -0.05  # but the faster-on-the-ground left wheel turned the robot right


def test_slip_noise_is_seeded_and_deterministic() -> None:
    def run(seed: int):
        port = open_sim("create2", slip=0.05, seed=seed)
        port.write(START_SAFE + bytes([137, 0, 228, 0x80, 0]))
        read_for(port, 2.0)
        return port.sim.truth

    a, b, c = run(1), run(1), run(2)
    assert a == b
    assert (a.x_m, a.y_m) != (c.x_m, c.y_m)
    assert a.y_m != 0.0  # the noise made the straight line wander


def test_command_latency_delays_the_wheels() -> None:
    port = open_sim("create1", latency=0.1)
    port.write(START_SAFE + bytes([145, 0, 200, 0, 200]))
    read_for(port, 0.5)
    first_moving = next(t.time_s for t in port.sim.trace if t.left_mps > 0)
    assert 0.1 <= first_moving <= 0.1 + 2 * 0.015
