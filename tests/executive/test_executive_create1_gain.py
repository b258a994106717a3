"""The executive on a Create 1 whose left motor runs 3 % fast, on the paper's experiment (issue 4 follow-up).

A Create 1 reports distance and angle as integers and (as users report; the simulator's default) drops
the fraction at every read: at 15 ms reads the mismatch's slow turn reads 0 every frame. The driver now
reads 19/20 rarely and learns the wheel gains from the reads (create_vc/driver/odometry.py), so the
ground truth stays near the plan. Figures (lockstep, deterministic; ``create-vc run
missions/paper_experiment.yaml --sim --sim-opts "gain_left=1.03&latency=0.015"``): true goal error
32 mm, worst true braking margin +8 mm (no violation); before the change the same run bumped into a wall.
Remainder kept by the firmware but the driver not told (it assumes "drop"): 70 mm, violation -3.6 mm.
"""

from __future__ import annotations

import math

import pytest
import serial
from test_executive_simruns import ROOT, SimRun, planned, run_on_sim

from create_vc.driver import Create
from create_vc.executive import execute
from create_vc.executive.executive import start_pose
from create_vc.executive.telemetry import RunLog
from create_vc.planner.workspace import Workspace

PAPER = str(ROOT / "missions" / "paper_experiment.yaml")


def run_told(path: str, sim_opts: str, remainder: str) -> SimRun:
    """Like run_on_sim, with the driver told what the firmware does with the remainder."""
    mission, _, ref = planned(path)
    heading = math.degrees(start_pose(mission, ref).heading_rad)
    url = (
        f"createsim://?model=create1&mission={path}&seed=1"
        f"&start={mission.start.x_m},{mission.start.y_m},{heading}&{sim_opts}"
    )
    port = serial.serial_for_url(url, baudrate=57600, timeout=0.1)
    create = Create(port, "create1", remainder=remainder)  # type: ignore[arg-type]
    with RunLog(None) as log:
        result = execute(
            create, ref, mission, clearance_at=Workspace.from_mission(mission).clearance_at, log=log
        )
    return SimRun(result, port, create, mission, ref, None, path)


def assert_safe_at_goal(run: SimRun, goal_tolerance_m: float, violation_m: float = 0.01) -> None:
    assert run.result.exit_code == 0, run.result.message()
    assert run.truth_goal_error() <= goal_tolerance_m
    assert run.worst_braking_violation() <= violation_m
    assert run.create.odometry_reads > 20 and run.create.odometry_reads_rejected == 0


def test_paper_experiment_with_a_fast_left_motor_and_latency_reaches_the_goal() -> None:
    run = run_on_sim(PAPER, "gain_left=1.03&latency=0.015", model="create1")
    assert_safe_at_goal(run, 0.05)
    # The driver really learned the mismatch (true 1.03 : 1.00) from the reads.
    left, right = run.create.odometry.wheel_gains
    assert left / right == pytest.approx(1.03, abs=0.006)


def test_paper_experiment_with_the_remainder_dropped_or_kept() -> None:
    """Both firmware behaviours reach the goal; told that the firmware keeps it, the driver is as good.

    Not told (the default "drop" assumption on keep firmware), each read may misplace up to a unit, so
    the bound is looser: the run is still safe to within 2 cm of the braking constraint.
    """
    assert_safe_at_goal(run_on_sim(PAPER, "remainder=drop&latency=0.015", model="create1"), 0.05)
    assert_safe_at_goal(run_told(PAPER, "remainder=keep&latency=0.015&gain_left=1.03", "keep"), 0.05)
    untold = run_on_sim(PAPER, "remainder=keep&latency=0.015", model="create1")
    # Issue 13: the "drop" gain set (gain_set.py) sees the kept remainders as contradicting reads and
    # falls back to least squares after the first few; measured 70 mm (was 32 mm), violation -3.6 mm.
    assert_safe_at_goal(untold, 0.08, violation_m=0.02)


def test_the_old_per_frame_reads_would_miss_the_drift() -> None:
    """The control: a driver told to stream 19/20 every frame (odometry_read_s=0) cannot see the turn."""
    mission, _, ref = planned(PAPER)
    heading = math.degrees(start_pose(mission, ref).heading_rad)
    url = (
        f"createsim://?model=create1&mission={PAPER}&seed=1"
        f"&start={mission.start.x_m},{mission.start.y_m},{heading}&gain_left=1.03"
    )
    port = serial.serial_for_url(url, baudrate=57600, timeout=0.1)
    create = Create(port, "create1", odometry_read_s=0.0)
    create.start_stream = _per_frame_stream(create)  # type: ignore[method-assign]
    with RunLog(None) as log:
        result = execute(
            create, ref, mission, clearance_at=Workspace.from_mission(mission).clearance_at, log=log
        )
    run = SimRun(result, port, create, mission, ref, None, PAPER)
    assert result.exit_code != 0 or run.truth_goal_error() > 0.15


def _per_frame_stream(create: Create):  # type: ignore[no-untyped-def]
    from create_vc.driver import DEFAULT_STREAM_IDS, Model

    original = create.start_stream

    def start_stream(ids=None):  # type: ignore[no-untyped-def]
        original((*DEFAULT_STREAM_IDS[Model.CREATE1], 19, 20) if ids is None else ids)

    return start_stream
