"""A Create 1 read over a bump or a hard stop corrects the pose, teaches the wheel gains nothing (issue 18).

The odometry learns per-wheel gains from truncated reads of 19/20 against a model of the motors'
accel-limited response to the commands (odometry.py, gain_set.py). A contact holds or slips the wheels,
and a step command (a stop from speed) puts the whole read on the ramp's onset, which the host knows to a
few ms only: such a read differs from the prediction for reasons that are not the gains. Before the fix,
one read spanning a bump's hard stop taught perfect wheels gains of ~0.997 (city_blocks, Create 1, 2 boxes:
1.6 degrees of hidden heading and a +60 mm braking violation). Measured on the old code with the sweeps
below: 3 of 12 bump runs learned 0.9966-0.9973, and 1 of 24 hard stops learned 0.9956; now all stay at 1.

Judged by the simulator's truth: the simulated motors' own gains (``physics.gain_left/right``, 1 here).
"""

from __future__ import annotations

import serial

from create_vc.driver import Create
from create_vc.driver.odometry import Odometry

#: A learned gain this close to the true one is right (the wrong ones measured were 0.0027-0.0044 off).
TOLERANCE = 5e-4


def _wait(robot: Create, sim: object, until_s: float) -> None:
    while sim.truth.time_s < until_s:  # type: ignore[attr-defined]
        robot.read_frame()


def _gain_errors(robot: Create, sim: object) -> tuple[float, float]:
    physics = sim.physics  # type: ignore[attr-defined]
    g = robot.odometry.wheel_gains
    return abs(g[0] - physics.gain_left), abs(g[1] - physics.gain_right)


def test_create1_bumping_a_box_learns_no_wheel_gain() -> None:
    for speed in (0.3, 0.4):
        for box_x in (0.8, 1.0, 1.5):
            port = serial.serial_for_url(
                f"createsim://?model=create1&seed=1&box={box_x},-0.3,{box_x + 0.3},0.3"
            )
            sim = port.sim
            with Create(port, model="create1") as robot:
                robot.full()
                robot.start_stream()
                robot.drive_direct(speed, speed)
                while not robot.read_frame().bumps.any_bump:
                    pass
                robot.stop()  # a step stop at the motors' deceleration, pressed against the box
                hit = sim.truth.time_s
                assert sim.truth.in_contact  # it really hit the box
                _wait(robot, sim, hit + 1.0)
                robot.drive_direct(-0.1, -0.1)  # back off (the bumper still pressed at first)
                _wait(robot, sim, hit + 2.0)
                robot.stop()
                _wait(robot, sim, hit + 3.5)
                assert robot.odometry_reads > 5
                assert max(_gain_errors(robot, sim)) < TOLERANCE, (speed, box_x, robot.odometry.wheel_gains)


def test_create1_hard_stop_from_speed_learns_no_wheel_gain() -> None:
    for speed in (0.3, 0.4, 0.5):
        for run_s in (1.3, 1.7, 2.1, 2.6):
            port = serial.serial_for_url("createsim://?model=create1&seed=1")
            sim = port.sim
            with Create(port, model="create1") as robot:
                robot.full()
                robot.start_stream()
                robot.drive_direct(speed, speed)
                _wait(robot, sim, run_s)
                robot.stop()
                _wait(robot, sim, run_s + 1.5)
                assert abs(sim.truth.x_m - robot.pose.x_m) < 0.003  # the reads still correct the pose
                assert max(_gain_errors(robot, sim)) < TOLERANCE, (speed, run_s, robot.odometry.wheel_gains)


def _drive_and_read(slipped: bool) -> tuple[Odometry, float]:
    """0.3 m/s on the wheel model, read at speed, then 0.495 s more (148.5 mm predicted) read as 140 mm:
    the odometry and its x (m) at the first read."""
    odometry = Odometry("create1")
    odometry.command(0.3, 0.3)
    for _ in range(60):
        odometry.predict(0.015)  # at speed after 0.3 s: the second interval is off the ramp
    odometry.update({19: int(odometry.pose.x_m * 1000.0), 20: 0}, 0.0)  # agrees with the prediction
    x0 = odometry.pose.x_m
    for _ in range(33):
        odometry.predict(0.015)
    if slipped:
        odometry.slipped()
    odometry.update({19: 140, 20: 0}, 0.0)
    return odometry, x0


def test_a_slipped_interval_corrects_the_pose_but_not_the_gains() -> None:
    learnt, _ = _drive_and_read(slipped=False)
    kept, x0 = _drive_and_read(slipped=True)
    assert max(learnt.wheel_gains) < 0.99  # the same read does teach the gains when nothing slipped
    assert kept.wheel_gains == (1.0, 1.0)
    # The read still corrects the pose: the interval moved what a report of 140 allows, [140, 141) mm.
    assert 0.140 <= kept.pose.x_m - x0 < 0.141
