"""Driver odometry against the simulator's ground truth (lockstep, perfect wheels unless stated)."""

from __future__ import annotations

import math
from typing import Any

import pytest
import serial

from create_vc.driver import DEFAULT_STREAM_IDS, Create, Model

#: A Create 1 stream that carries distance/angle itself (so they are read every frame).
C1_STREAM_WITH_ODOMETRY = (*DEFAULT_STREAM_IDS[Model.CREATE1], 19, 20)


def sim_port(model: str, **params: object) -> Any:
    query = "&".join(f"{key}={value}" for key, value in {"model": model, **params}.items())
    return serial.serial_for_url(f"createsim://?{query}")


def _angle_diff(a: float, b: float) -> float:
    return math.remainder(a - b, math.tau)


def drive_straight(robot: Create, distance_m: float, top_mps: float = 0.3) -> None:
    """Drive forward by ``distance_m`` as the odometry measures it, slowing down near the end."""
    x0, y0, _ = robot.pose
    sent = None
    while True:
        robot.read_frame()
        done = math.hypot(robot.pose.x_m - x0, robot.pose.y_m - y0)
        remaining = distance_m - done
        if remaining <= 0.002:
            break
        speed = round(min(top_mps, max(0.06, 1.5 * remaining)), 2)
        if speed != sent:
            robot.drive(speed, math.inf)
            sent = speed
    robot.stop()


def turn_by(robot: Create, angle_rad: float, top_mps: float = 0.15) -> None:
    """Spin counter-clockwise by ``angle_rad`` as the odometry measures it."""
    target = robot.pose.heading_rad + angle_rad
    sent = None
    while True:
        robot.read_frame()
        remaining = _angle_diff(target, robot.pose.heading_rad)
        if remaining <= math.radians(0.3):
            break
        speed = round(min(top_mps, max(0.06, 0.3 * remaining)), 2)
        if speed != sent:
            robot.spin(speed)
            sent = speed
    robot.stop()


def settle(robot: Create, frames: int = 20) -> None:
    for _ in range(frames):
        robot.read_frame()


def assert_pose_matches_truth(robot: Create, sim: Any, tol_m: float, tol_rad: float) -> None:
    truth = sim.truth
    pose = robot.pose
    assert math.hypot(pose.x_m - truth.x_m, pose.y_m - truth.y_m) < tol_m
    assert abs(_angle_diff(pose.heading_rad, truth.heading_rad)) < tol_rad


def test_create2_square_of_two_metres_closes_within_a_centimetre() -> None:
    port = sim_port("create2", accel=1.5)  # the motors this open-loop square was tuned on
    sim = port.sim
    with Create(port, wheel_accel_mps2=1.5) as robot:
        robot.full()
        robot.start_stream()
        settle(robot, 3)
        for _ in range(4):
            drive_straight(robot, 2.0)
            settle(robot)
            assert_pose_matches_truth(robot, sim, 0.01, math.radians(1.0))
            turn_by(robot, math.pi / 2)
            settle(robot)
            assert_pose_matches_truth(robot, sim, 0.01, math.radians(1.0))
        truth = sim.truth
        # The loop really closed: the robot is back near its start facing the same way.
        assert math.hypot(truth.x_m, truth.y_m) < 0.05
        assert abs(_angle_diff(truth.heading_rad, 0.0)) < math.radians(3.0)
        assert math.hypot(robot.pose.x_m - truth.x_m, robot.pose.y_m - truth.y_m) < 0.01


def test_create2_encoder_wrap_forwards_and_backwards() -> None:
    port = sim_port("create2", accel=1.5)  # the motors this open-loop drive was tuned on
    sim = port.sim
    with Create(port, wheel_accel_mps2=1.5) as robot:
        robot.full()
        robot.start_stream()
        settle(robot, 3)
        lefts: list[int] = []
        for speed in (0.5, -0.5):
            robot.drive(speed, math.inf)
            t_end = robot.clock.now() + 31.0  # 15.5 m each way: past the 14.57 m to +-32767 counts
            while robot.clock.now() < t_end:
                lefts.append(robot.read_frame().values[43])
            robot.stop()
            settle(robot)
            assert_pose_matches_truth(robot, sim, 0.005, math.radians(0.2))
        # The counts really rolled over, in both directions.
        jumps = [b - a for a, b in zip(lefts, lefts[1:], strict=False)]
        assert any(j < -60000 for j in jumps) and any(j > 60000 for j in jumps)
        assert abs(sim.truth.x_m) < 0.05  # back where it started


def test_create2_with_wheel_gain_needs_calibration() -> None:
    # A 3% larger right wheel makes the robot drift; the driver's per-wheel scale corrects it.
    for right_scale, tolerance in ((1.0, None), (1.03, 0.01)):
        port = sim_port("create2", scale_right=1.03)  # a wheel-size error: invisible to the encoders
        sim = port.sim
        with Create(port, right_scale=right_scale) as robot:
            robot.full()
            robot.start_stream()
            settle(robot, 3)
            drive_straight(robot, 1.5)
            settle(robot)
            error = math.hypot(robot.pose.x_m - sim.truth.x_m, robot.pose.y_m - sim.truth.y_m)
            if tolerance is None:
                assert error > 0.02
            else:
                assert error < tolerance


def test_create1_slow_turn_with_dropped_remainders() -> None:
    """The per-frame path: a stream that carries 19/20 itself, read (and truncated) every 15 ms."""
    port = sim_port("create1")  # remainder=drop is the Create 1 default
    sim = port.sim
    with Create(port, model="create1") as robot:
        robot.full()
        robot.start_stream(C1_STREAM_WITH_ODOMETRY)
        settle(robot, 3)
        zero_angle_frames = 0
        robot.spin(0.02)  # 0.155 rad/s = 8.9 deg/s: 0.13 deg per 15 ms frame, every report reads 0
        t_end = robot.clock.now() + 10.0
        while robot.clock.now() < t_end:
            zero_angle_frames += robot.read_frame().values[20] == 0
        robot.stop()
        settle(robot)
        truth = sim.truth
        assert truth.heading_rad > math.radians(80)
        assert zero_angle_frames > 600  # the firmware really reported nothing
        assert abs(_angle_diff(robot.pose.heading_rad, truth.heading_rad)) < math.radians(2.0)


def test_create1_square_with_dropped_remainders() -> None:
    port = sim_port("create1")
    sim = port.sim
    with Create(port, model="create1") as robot:
        robot.full()
        robot.start_stream()
        settle(robot, 3)
        for _ in range(4):
            drive_straight(robot, 1.0, top_mps=0.2)
            turn_by(robot, math.pi / 2, top_mps=0.1)
        settle(robot)
        assert_pose_matches_truth(robot, sim, 0.03, math.radians(3.0))


def test_create1_naive_summing_would_fail_the_same_turn() -> None:
    """The control for the slow-turn test: read every frame as if the firmware kept the remainder (it
    drops it), the estimate never passes the first unreported degree and the slow turn is lost."""
    port = sim_port("create1")
    sim = port.sim
    with Create(port, model="create1", remainder="keep") as robot:
        robot.full()
        robot.start_stream(C1_STREAM_WITH_ODOMETRY)
        robot.spin(0.02)
        t_end = robot.clock.now() + 5.0
        while robot.clock.now() < t_end:
            robot.read_frame()
        robot.stop()
        settle(robot)
        assert sim.truth.heading_rad > math.radians(40)
        assert robot.pose.heading_rad == pytest.approx(0.0, abs=math.radians(1.0))


@pytest.mark.parametrize("model", ["create1", "create2"])
def test_one_shot_odometry_reads_while_streaming_keep_the_pose(model: str) -> None:
    """Queries of the odometry packets mid-stream (which reset 19/20 on the robot) lose no motion."""
    ids = [19, 20, 35] if model == "create1" else [43, 44, 35]
    port = sim_port(model)
    sim = port.sim
    with Create(port, model=model) as robot:
        robot.full()
        robot.start_stream()
        settle(robot, 3)
        robot.drive(0.25, 1.2)
        for i in range(400):
            robot.read_frame()
            if i % 10 == 0:
                robot.query(ids)
        robot.stop()
        settle(robot)
        assert math.hypot(sim.truth.x_m, sim.truth.y_m) > 1.0
        assert_pose_matches_truth(robot, sim, 0.01, math.radians(1.0))
