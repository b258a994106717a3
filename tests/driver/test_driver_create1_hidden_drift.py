"""A Create 1 holding a straight line on a mismatched motor: the hidden residual turn (issue 13).

Create 1 reports only integer distance/angle (19/20), truncated with the remainder dropped at each read
(docs/oi_notes.md §6, create_robot #28, libcreate #22). A host that steers by the odometry's heading
offsets the motor mismatch the odometry has learned, so what is left of the turn (its gain error) may
stay inside the (-1, 1) degree a 0 report allows read after read, and never be corrected: under a 3 %
fast left motor the old fixed 3 s angle reads left the heading drifting ~0.2 degree/m on the simulator
(results/bench_execution.md, city_blocks). The driver now reads the angle when the gains the reads still
allow could have turned it by about a degree (create1_counters.py, gain_set.py).

The check is against the simulator's ground truth, not the odometry: a 14 m line held with a
proportional heading-and-offset controller on the odometry's pose must end with the true heading within
1.5 degrees of the line and the true lateral offset within 0.35 m. Measured: 0.45 degree, 227 mm (at
18 m: 0.27 degree, 255 mm: bounded); the old driver (fixed 3 s angle reads, least-squares gains):
-4.32 degrees, -495 mm (at 10 m -2.97, 18 m -5.69: growing). Not monotone: at 6 m the new driver is
3.2 degrees off (the old one 1.6), before the read that corrects it.
"""

from __future__ import annotations

import math

import serial

from create_vc.driver import Create

LENGTH_M = 14.0
SPEED_MPS = 0.3


def hold_the_line(robot: Create) -> None:
    """Drive along y = 0 to x = LENGTH_M, steering on the odometry's pose (heading and offset)."""
    sent = None
    while True:
        robot.read_frame()
        x, y, heading = robot.pose
        if x >= LENGTH_M:
            break
        omega = -2.0 * heading - 3.0 * y  # rad/s: back onto the line
        half = omega * 0.258 / 2.0
        command = (round(SPEED_MPS - half, 3), round(SPEED_MPS + half, 3))
        if command != sent:
            robot.drive_direct(*command)
            sent = command
    robot.stop()


def test_create1_with_a_fast_left_motor_holds_a_straight_line_in_truth() -> None:
    port = serial.serial_for_url("createsim://?model=create1&gain_left=1.03&seed=1")
    sim = port.sim
    with Create(port, model="create1") as robot:
        robot.full()
        robot.start_stream()
        hold_the_line(robot)
        truth = sim.truth
        assert truth.x_m > LENGTH_M - 0.1  # it really drove the line (the odometry's x is near the truth's)
        # The truth, not the odometry: heading and offset from the line the host held by odometry.
        assert abs(math.degrees(math.remainder(truth.heading_rad, math.tau))) < 1.5
        assert abs(truth.y_m) < 0.35
        assert robot.odometry_reads > 10 and robot.odometry_reads_rejected == 0
