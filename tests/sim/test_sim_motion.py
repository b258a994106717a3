"""Physics through the byte interface: raw Drive / Drive Direct bytes against the ground truth."""

from __future__ import annotations

import math

import pytest

from firmware_protocol import StreamParser, geometry
from tests.support.sim import ask, heading_error_deg, open_sim, read_for, s16, wrap_delta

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


def _encoders_while_driving(port, command: bytes, seconds: float):
    """Encoder count changes (left, right) over ``seconds`` of ``command``, and the truth at the end."""
    port.write(START_SAFE)
    before = ask(port, bytes([142, 101]), 28)
    t = _settle(port, command, seconds)
    after = ask(port, bytes([142, 101]), 28)
    left = wrap_delta(s16(after[0:2]), s16(before[0:2]))
    right = wrap_delta(s16(after[2:4]), s16(before[2:4]))
    return left, right, t


def test_motor_gain_shows_in_the_encoders_and_the_ground_truth() -> None:
    straight = bytes([137, 0, 228, 0x80, 0])
    left, right, t = _encoders_while_driving(open_sim("create2", gain_left=1.05), straight, 3.0)
    # The left motor really runs 5 % fast: its encoder counts 5 % more ...
    assert left / right == pytest.approx(1.05, abs=0.005)
    assert t.left_mps == pytest.approx(1.05 * 0.228) and t.right_mps == pytest.approx(0.228)
    # ... and the faster left wheel turns the robot right, by what the encoders say.
    b = geometry("create2").wheel_base_m
    mm_per_count = geometry("create2").mm_per_count
    encoder_turn = (right - left) * mm_per_count / 1000.0 / b
    assert t.heading_rad < -0.05
    assert t.heading_rad == pytest.approx(encoder_turn, abs=0.01)


def test_wheel_scale_shows_in_the_ground_truth_only() -> None:
    straight = bytes([137, 0, 228, 0x80, 0])
    left, right, t = _encoders_while_driving(open_sim("create2", scale_left=1.05), straight, 3.0)
    assert abs(left - right) <= 1  # the encoders say straight: both wheels turn alike
    assert t.left_mps == pytest.approx(0.228) and t.right_mps == pytest.approx(0.228)
    assert t.heading_rad < -0.05  # but the bigger left wheel covers more ground: the robot curved right
    assert t.speed_mps == pytest.approx(0.228 * (1.05 + 1.0) / 2)  # the body's speed over ground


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


def test_slip_noise_is_relative_white_and_per_wheel() -> None:
    """The slip model itself: each tick the ground travel is the wheel travel times 1 + N(0, σ²) per wheel."""
    import numpy as np

    from create_vc.sim.physics import Physics
    from create_vc.sim.world import Room

    sigma, b, dt = 0.01, 0.235, 0.015
    body = Physics(wheel_base_m=b, radius_m=0.17, room=Room(), slip_std=sigma, rng=np.random.default_rng(5))
    body.left_mps = body.right_mps = 0.2
    body.set_targets(0.2, 0.2)
    ratios, turns = [], []
    for _ in range(20000):
        x, y, h = body.x_m, body.y_m, body.heading_rad
        wheel_left, wheel_right = body.step(dt)
        ratios.append(math.hypot(body.x_m - x, body.y_m - y) / wheel_left - 1.0)
        turns.append(((body.heading_rad - h + math.pi) % (2 * math.pi) - math.pi) * b / wheel_left)
    mean_noise, diff_noise = np.array(ratios), np.array(turns)  # (n_l + n_r)/2 and n_r − n_l
    assert abs(mean_noise.mean()) < 3 * sigma / math.sqrt(2 * 20000)  # unbiased
    assert mean_noise.std() == pytest.approx(sigma / math.sqrt(2), rel=0.05)  # relative, per wheel
    assert diff_noise.std() == pytest.approx(sigma * math.sqrt(2), rel=0.05)  # the wheels independent
    lag1 = np.corrcoef(diff_noise[:-1], diff_noise[1:])[0, 1]
    assert abs(lag1) < 0.03  # white (4σ of the estimate): no correlation from one tick to the next
