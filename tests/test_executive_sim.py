"""The executive on the simulator: every mission reaches its goal, perfect and imperfect, within the
braking constraint at the simulator's ground-truth pose; faults stop the wheels and end with exit 1."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from test_executive_simruns import mission_paths, planned, run_on_sim

from create_vc.driver.motion import STOP

MISSIONS = mission_paths()
IDS = [p.stem for p in MISSIONS]
# 3 % wheel gain mismatch, slip noise, 15 ms command latency; Create 2 speed steps are on by default.
# Slip noise of 0.2 % per 15 ms tick already gives ~5 cm (1σ) of unobservable drift over 20 m; the
# braking monitor's dead-reckoning margin (0.3 %/m) covers that, not the 1 % of the stress benchmark.
IMPERFECT = "gain_left=1.03&slip=0.002&latency=0.015"
# Fault runs use the embedded two-box room: a known ~25 s run, so faults at 5-6 s hit it mid-way.
FAULT_MISSION = next(p for p in MISSIONS if p.stem == "exec-two-boxes")


@pytest.mark.parametrize("path", MISSIONS, ids=IDS)
def test_perfect_wheels_reach_the_goal_safely(path: Path) -> None:
    run = run_on_sim(path)
    assert run.result.exit_code == 0, run.result.message()
    assert run.result.final_position_error_m < 0.01
    assert run.truth_goal_error() < 0.01
    assert run.worst_braking_violation() <= 0.01
    assert run.wheel_targets() == (0.0, 0.0)
    assert run.result.max_lateral_error_m < 0.03


@pytest.mark.parametrize("path", MISSIONS, ids=IDS)
def test_imperfect_wheels_reach_the_goal_safely(path: Path) -> None:
    # The odometry is calibrated for the left wheel's 3 % gain (as after a calibration drive): the gain
    # error is invisible to the encoders, so no executive could correct it uncalibrated (see the README).
    run = run_on_sim(path, IMPERFECT, calibrate=(1.03, 1.0), seed=7)  # steps: on by default on Create 2
    assert run.result.exit_code == 0, run.result.message()
    assert run.result.final_position_error_m < 0.03
    assert run.truth_goal_error() < 0.1  # slip drift is invisible to the encoders (see IMPERFECT)
    assert run.worst_braking_violation() <= 0.01
    assert run.result.max_lateral_error_m < 0.03


def _midpoint_box(path: Path) -> str:
    _, _, ref = planned(str(path))
    x, y, _, _ = ref.at(ref.length_m * 0.5)
    return f"box={x - 0.05},{y - 0.05},{x + 0.05},{y + 0.05}"


def _assert_stopped_at_once(run, code: str, fault_time: float | None = None) -> None:
    assert run.result.exit_code == 1
    assert run.result.stop_code == code, run.result.message()
    assert run.create.last_command == STOP
    assert run.wheel_targets() == (0.0, 0.0)
    assert "s=" in run.result.message() and "x=" in run.result.message()


def test_unmapped_box_ends_the_run_with_a_bump_and_stops_within_one_frame(tmp_path: Path) -> None:
    path = FAULT_MISSION
    log = tmp_path / "run.jsonl"
    run = run_on_sim(path, _midpoint_box(path), log_path=log)
    _assert_stopped_at_once(run, "bump")
    # Ground truth: the first tick in contact, and the tick where the wheel targets went to zero.
    trace = run.sim.trace
    contact = next(row.time_s for row in trace if row.bump_left or row.bump_right)
    import json

    events = [json.loads(line) for line in log.read_text().splitlines()]
    fault = next(e for e in events if e.get("event") == "fault")
    # the frame that reports the bump comes at most one 15 ms period (plus its transmit time) after contact
    assert 0.0 <= fault["t"] - contact <= 0.015 + 0.005
    # the stop is the very next command: no step line after the fault
    assert events[-1]["kind"] == "summary" and events[-2] is fault


def test_stream_cut_stops_the_robot() -> None:
    run = run_on_sim(FAULT_MISSION, "stop_stream_at=6")
    _assert_stopped_at_once(run, "stream")
    assert "stream" in run.result.reason


def test_wheel_drop_stops_the_robot() -> None:
    run = run_on_sim(FAULT_MISSION, "wheel_drop_at=5")
    _assert_stopped_at_once(run, "wheel_drop")


def test_cliff_stops_the_robot() -> None:
    run = run_on_sim(FAULT_MISSION, "cliff_at=5")
    _assert_stopped_at_once(run, "cliff")


def test_ctrl_c_stops_the_wheels() -> None:
    def interrupt(progress: dict) -> None:
        if progress["s"] > 1.0:
            raise KeyboardInterrupt

    run = run_on_sim(FAULT_MISSION, progress=interrupt)
    _assert_stopped_at_once(run, "interrupted")


def test_unexpected_exception_still_stops_the_wheels() -> None:
    def boom(progress: dict) -> None:
        if progress["s"] > 0.5:
            raise RuntimeError("boom")

    run = run_on_sim(FAULT_MISSION, progress=boom)
    _assert_stopped_at_once(run, "exception")
    assert "RuntimeError: boom" in run.result.reason


def test_disconnect_is_a_device_failure() -> None:
    run = run_on_sim(FAULT_MISSION, "disconnect_at=5")
    assert run.result.exit_code == 3 and run.result.stop_code == "connection"


def test_commanded_speed_respects_accel_and_decel(tmp_path: Path) -> None:
    import json

    path = FAULT_MISSION
    log = tmp_path / "run.jsonl"
    run = run_on_sim(path, IMPERFECT, calibrate=(1.03, 1.0), log_path=log)
    assert run.result.exit_code == 0
    robot = run.mission.robot
    steps = [json.loads(line) for line in log.read_text().splitlines()]
    steps = [s for s in steps if s["kind"] == "step" and s["phase"] == "track"]
    for a, b in zip(steps, steps[1:], strict=False):
        dt = b["t"] - a["t"]
        dv = b["v_cmd"] - a["v_cmd"]
        assert -robot.decel_mps2 * dt - 1e-9 <= dv <= robot.accel_mps2 * dt + 1e-9 or "events" in b
    assert math.isfinite(run.result.min_braking_margin_m)


def test_flat_battery_refuses_to_start() -> None:
    from create_vc.errors import DeviceError

    with pytest.raises(DeviceError, match="battery"):
        run_on_sim(FAULT_MISSION, "battery_charge=60")


def test_low_battery_warns_but_runs() -> None:
    run = run_on_sim(FAULT_MISSION, "battery_charge=450")
    assert run.result.ok and any("battery low" in w for w in run.result.warnings)


def test_odometry_jump_stops_the_robot() -> None:
    from create_vc.driver.odometry import Pose2D

    done = []

    def jump(progress: dict, port, create) -> None:
        if progress["s"] > 1.0 and not done:
            x, y, h = create.pose
            create.odometry.reset(Pose2D(x + 0.3, y, h))  # what a corrupt encoder reading would do
            done.append(True)

    run = run_on_sim(FAULT_MISSION, hook=jump)
    _assert_stopped_at_once(run, "odometry_jump")


def test_unexpected_mode_stops_the_robot() -> None:
    def passive(progress: dict, port, create) -> None:
        if progress["s"] > 1.0:
            port.write(bytes([131 + 1]))  # Full (132) behind the executive's back: it expects Safe

    run = run_on_sim(FAULT_MISSION, hook=passive)
    _assert_stopped_at_once(run, "mode")
    assert "FULL" in run.result.reason
