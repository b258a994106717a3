"""Create 1 sparse odometry reads against the simulator's ground truth, with a 3 % motor mismatch.

The robot's left motor runs 3 % fast (createsim ``gain_left=1.03``: the firmware's counters see it, the
command does not). Read every 15 ms the resulting slow turn truncates to 0 degrees each frame; the
driver's default reads 19 every ~0.5 s and 20 every ~3 s and learns the wheel gains from them.
Figures measured by these tests (lockstep, deterministic): 2 m line 14 mm / 0.6 deg, 1 m square
3 mm (worst corner 6 mm); with 15 ms latency 9 mm and 17 mm; with the firmware keeping the remainder
(driver told) 20 mm and 3 mm.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
from test_driver_odometry_sim import (
    C1_STREAM_WITH_ODOMETRY,
    drive_straight,
    settle,
    sim_port,
    turn_by,
)

from create_vc.driver import STALL_PERIODS, STREAM_PERIOD_S, Create

#: Pose error bound (m) against the truth for the 2 m line and at every corner of the 1 m square.
BOUND_M = 0.04


def _error(robot: Create, sim: Any) -> float:
    return math.hypot(robot.pose.x_m - sim.truth.x_m, robot.pose.y_m - sim.truth.y_m)


def _line(robot: Create, sim: Any) -> float:
    drive_straight(robot, 2.0, 0.3)
    settle(robot)
    return _error(robot, sim)


def _square(robot: Create, sim: Any) -> float:
    worst = 0.0
    for _ in range(4):
        drive_straight(robot, 1.0, 0.3)
        settle(robot)
        worst = max(worst, _error(robot, sim))
        turn_by(robot, math.pi / 2, 0.15)
        settle(robot)
        worst = max(worst, _error(robot, sim))
    return worst


CASES = [
    ("gain_left=1.03", "drop"),
    ("gain_left=1.03&latency=0.015", "drop"),
    ("gain_left=1.03&remainder=keep", "keep"),
]


@pytest.mark.parametrize(("opts", "remainder"), CASES)
@pytest.mark.parametrize("path", [_line, _square], ids=["line_2m", "square_1m"])
def test_create1_mismatched_motor_odometry_stays_within_a_few_cm(
    opts: str, remainder: str, path: Any
) -> None:
    params = dict(pair.split("=") for pair in opts.split("&"))
    port = sim_port("create1", **params)
    sim = port.sim
    with Create(port, model="create1", remainder=remainder) as robot:  # type: ignore[arg-type]
        robot.full()
        robot.start_stream()
        settle(robot, 3)
        assert path(robot, sim) < BOUND_M
        assert robot.odometry_reads > 10 and robot.odometry_reads_rejected == 0
        left, right = robot.odometry.wheel_gains
        assert left / right == pytest.approx(1.03, abs=0.008)  # the mismatch was learned


def test_create1_per_frame_reads_cannot_see_the_mismatch() -> None:
    """The control: the same line with 19/20 in the stream (read and truncated every 15 ms)."""
    port = sim_port("create1", gain_left=1.03)
    sim = port.sim
    with Create(port, model="create1") as robot:
        robot.full()
        robot.start_stream(C1_STREAM_WITH_ODOMETRY)
        settle(robot, 3)
        zero_angle = 0
        robot.drive(0.3, math.inf)
        for _ in range(400):
            zero_angle += robot.read_frame().values[20] == 0
        robot.stop()
        settle(robot)
        assert zero_angle > 390  # the ~2 deg/s turn reads 0 in (nearly) every frame
        assert _error(robot, sim) > 0.05 and abs(sim.truth.heading_rad) > math.radians(8)


@pytest.mark.parametrize("latency", [0.0, 0.015])
def test_odometry_reads_never_stall_and_hand_out_the_safety_packets(latency: float) -> None:
    """The reads pause the stream; the driver's stall check allows for it and the reply is a frame."""
    port = sim_port("create1", gain_left=1.03, latency=latency)
    with Create(port, model="create1") as robot:
        robot.full()
        robot.start_stream()
        settle(robot, 3)
        robot.drive(0.3, math.inf)
        frames = [robot.read_frame() for _ in range(700)]  # raises StreamStalled on a stall
        robot.stop()
    queried = [f for f in frames if f.queried]
    assert len(queried) == robot.odometry_reads >= 15
    assert all({7, 35, 19}.issubset(f.values) for f in queried)
    assert sum(20 in f.values for f in queried) >= 3  # the angle less often
    gaps = [b.time_s - a.time_s for a, b in zip(frames, frames[1:], strict=False)]
    # Without latency the line is never silent for 3 periods; latency adds its one-way delay to the resume.
    assert max(gaps) < STALL_PERIODS * STREAM_PERIOD_S + latency
    assert robot.stream_stats.corrupt_frames == 0
