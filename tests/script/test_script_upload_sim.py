"""Upload, verify and play compiled scripts on the simulated Create 1 (createsim://), then check truth.

After Play Script the test sends nothing and reads nothing from the port: it only sleeps on the port's
clock, checks that the robot received no byte meanwhile, then looks at the simulator's ground truth.

Tolerance: the simulated robot must stop within GOAL_TOLERANCE_M = 5 cm of the goal. Measured (seed 1,
the simulator's default 1.5 m/s² motors, compiled for 1.5 m/s²): box-detour 0.2 cm, corridor 0.3 cm;
missions/: city_blocks 1.8, cluster_i 1.7, cluster_ii 0.7, office 0.5, paper_experiment 0.2 cm. The
residue is mostly Wait Distance ending on a 15 ms tick (about 5 mm of arc, 1° on a 0.3 m arc, at
0.35 m/s) followed by a long line. The compiler's predicted time must match the simulated one within
1 %, its predicted end within 1 cm.
"""

from __future__ import annotations

import glob
import math
import os
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import serial
import yaml

from create_vc.driver import Create
from create_vc.errors import DeviceError, PlanningError
from create_vc.mission import load_mission, mission_to_dict
from create_vc.plan_file import plan_from_dict, plan_to_dict
from create_vc.planner import plan_mission
from create_vc.script.compiler import FirmwareModel, ScriptOptions, compile_plan
from create_vc.script.upload import show_script, simulated_outcome, upload_script
from tests.script.truth import exact_clearance
from tests.support.missions import robot_dict

GOAL_TOLERANCE_M = 0.05
SIM_FIRMWARE = FirmwareModel(accel_mps2=1.5, decel_bound_mps2=0.5)
REPO = Path(__file__).resolve().parents[2]

_BOX = {
    "name": "box-detour",
    "robot": robot_dict("create1"),
    "world": {
        "boundary": [[0, 0], [4, 0], [4, 3], [0, 3]],
        "obstacles": [[[1.5, 1], [2.5, 1], [2.5, 2], [1.5, 2]]],
    },
    "start": {"x": 0.5, "y": 0.5, "heading": 90},
    "goal": {"x": 3.5, "y": 2.5},
}
_CORRIDOR = {
    "name": "corridor",
    "robot": {
        "model": "create1",
        "radius": 0.17,
        "max_speed": 0.4,
        "accel": 0.2,
        "decel": 0.2,
        "min_turn_radius": 0.3,
    },
    "world": {
        "boundary": [[0, 0], [5, 0], [5, 2], [0, 2]],
        "obstacles": [
            [[1.5, 0], [2.0, 0], [2.0, 1.2], [1.5, 1.2]],
            [[3.0, 0.8], [3.5, 0.8], [3.5, 2], [3.0, 2]],
        ],
    },
    "start": {"x": 0.5, "y": 0.5},
    "goal": {"x": 4.5, "y": 1.5},
}


def _write(tmp: Path, data: dict) -> Path:
    path = tmp / f"{data['name']}.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def _as_create1(path: Path, tmp: Path) -> Path:
    """The mission file, with its robot switched to a Create 1 when it names another model."""
    mission = load_mission(path)
    if mission.robot.model == "create1":
        return path
    data = mission_to_dict(replace(mission, robot=replace(mission.robot, model="create1")))
    out = tmp / f"c1-{path.name}"
    out.write_text(yaml.safe_dump(data), encoding="utf-8")
    return out


def _sim(mission_path: Path, start: tuple[float, float, float], extra: str = "") -> serial.SerialBase:
    x, y, h = start
    # accel=1.5: the motors these scripts are compiled for (SIM_FIRMWARE), not the spec default.
    url = (
        f"createsim://?model=create1&mission={mission_path}&seed=1&start={x!r},{y!r},{math.degrees(h)!r}"
        f"&accel={SIM_FIRMWARE.accel_mps2}{extra}"
    )
    return serial.serial_for_url(url, baudrate=57600, timeout=0.1)


def _play_and_measure(mission_path: Path) -> tuple[object, object]:
    mission = load_mission(mission_path)
    plan = plan_from_dict(plan_to_dict(plan_mission(mission)), str(mission_path))
    script = compile_plan(plan, ScriptOptions(firmware=SIM_FIRMWARE))
    port = _sim(mission_path, script.start_pose)
    try:
        result = upload_script(port, script.body, play=True)
        assert result.stored == script.body and result.played
        received = port.sim.stats.bytes_in
        started = port.sim.truth.time_s
        outcome = simulated_outcome(port, script)  # sleeps on the clock; no reads, no writes
        assert port.sim.stats.bytes_in == received  # the robot got no host byte while playing
        # Independently of the simulator's contact flag: the true disc never reaches a wall (shapely).
        xy = np.array([(row.x_m, row.y_m) for row in port.sim.trace if row.time_s >= started])
        assert float(np.min(exact_clearance(mission, xy, inflation_m=mission.robot.radius_m))) > 0.0
    finally:
        port.close()
    return script, outcome


@pytest.mark.parametrize("data", [_BOX, _CORRIDOR], ids=lambda d: d["name"])
def test_script_plays_to_the_goal_without_host(data: dict, tmp_path: Path) -> None:
    script, outcome = _play_and_measure(_write(tmp_path, data))
    gx, gy = script.goal
    error = math.hypot(outcome.x_m - gx, outcome.y_m - gy)
    assert error < GOAL_TOLERANCE_M
    assert not outcome.touched
    assert outcome.duration_s == pytest.approx(script.predicted.duration_s, rel=0.01)
    px, py, _ = script.predicted.end_pose
    assert math.hypot(outcome.x_m - px, outcome.y_m - py) < 0.01


def test_every_repository_mission_that_fits(tmp_path: Path) -> None:
    paths = sorted(glob.glob(str(REPO / "missions" / "*.yaml")))
    fitted = 0
    for p in paths:
        path = _as_create1(Path(p), tmp_path)
        try:
            script, outcome = _play_and_measure(path)
        except PlanningError as error:
            # The only acceptable refusals say why no safe script exists; never a silent bad script.
            assert re.search(r"over by \d+|Drive radius|braking constraint", str(error)), str(error)
            continue
        fitted += 1
        gx, gy = script.goal
        assert math.hypot(outcome.x_m - gx, outcome.y_m - gy) < GOAL_TOLERANCE_M, p
        assert not outcome.touched, p
        assert outcome.duration_s == pytest.approx(script.predicted.duration_s, rel=0.01), p
        # Open loop with speed steps costs some time against the plan, never a lot (measured +3..+10 %).
        assert 0.8 * script.plan_time_s < outcome.duration_s < 1.3 * script.plan_time_s, p
        px, py, _ = script.predicted.end_pose
        assert math.hypot(outcome.x_m - px, outcome.y_m - py) < 0.01, p  # the docstring's promise
    assert fitted >= 1 or not paths


def test_script_time_against_the_closed_loop_executive(tmp_path: Path) -> None:
    """The same mission driven by `create-vc run --sim` (closed loop) and played as a script."""
    from typer.testing import CliRunner

    from create_vc.cli import app

    path = _write(tmp_path, _BOX)
    result = CliRunner().invoke(app, ["run", str(path), "--sim"])
    assert result.exit_code == 0, result.output
    executive_s = float(re.search(r"goal reached in ([\d.]+) s", result.output).group(1))  # type: ignore[union-attr]
    script, outcome = _play_and_measure(path)
    # Measured: executive 21.9 s, script 21.8 s predicted, 21.7 s simulated, plan 21.2 s.
    assert outcome.duration_s == pytest.approx(executive_s, rel=0.15)


def test_show_script_reads_back_and_a_mismatch_is_a_device_error(tmp_path: Path) -> None:
    path = _write(tmp_path, _BOX)
    mission = load_mission(path)
    port = _sim(path, (mission.start.x_m, mission.start.y_m, 0.0))
    try:
        body = bytes([131, 137, 0, 100, 128, 0, 156, 0, 50, 137, 0, 0, 128, 0])
        assert upload_script(port, body).stored == body
        # upload_script's driver closed the port (the robot stays powered): ask again on a new session.
        port.open()
        robot = Create(port, model="create1")
        try:
            robot.connect()
            assert show_script(robot) == body
        finally:
            robot.close()
        # Not played: the robot has not moved.
        port.clock.sleep(1.0)
        assert port.sim.truth.left_mps == 0.0 and port.sim.truth.x_m == pytest.approx(mission.start.x_m)
    finally:
        port.close()
    # Bytes corrupted on the way in: the read-back differs and the upload says so (exit code 3).
    bad = _sim(path, (mission.start.x_m, mission.start.y_m, 0.0), "&in_corrupt_rate=0.2")
    try:
        with pytest.raises(DeviceError):
            upload_script(bad, bytes([131, 137, 0, 100, 128, 0, 156, 0, 50, 137, 0, 0, 128, 0] * 7))
    finally:
        bad.close()


def test_no_answer_is_a_device_error(tmp_path: Path) -> None:
    port = serial.serial_for_url("loop://", timeout=0.05)
    try:
        with pytest.raises(DeviceError):
            upload_script(port, bytes([131]))
    finally:
        port.close()
    assert os.path.exists(tmp_path)


def _play(path: Path, extra: str) -> tuple[object, serial.SerialBase]:
    mission = load_mission(path)
    plan = plan_from_dict(plan_to_dict(plan_mission(mission)), str(path))
    script = compile_plan(plan, ScriptOptions(firmware=SIM_FIRMWARE))
    port = _sim(path, script.start_pose, extra)
    upload_script(port, script.body, play=True)
    return script, port


def test_a_bump_does_not_stop_the_script(tmp_path: Path) -> None:
    """The documented limit: an unmapped box on the first line is hit, and the script plays on."""
    path = _write(tmp_path, _CORRIDOR)
    script, port = _play(path, "&box=0.95,1.0,1.15,1.2")
    try:
        outcome = simulated_outcome(port, script)
        assert outcome.touched
        assert port.sim.mode == 2  # still Safe: no reflex for a bump
        gx, gy = script.goal
        assert math.hypot(outcome.x_m - gx, outcome.y_m - gy) > 0.5  # it did not get there
        # It still ran to its end: the wheels stopped only at the final Drive 0, near the predicted time.
        assert outcome.duration_s == pytest.approx(script.predicted.duration_s, rel=0.15)
    finally:
        port.close()


def test_a_cliff_stops_the_script_for_good(tmp_path: Path) -> None:
    """Safe mode's reflex: a cliff stops the motors and drops to Passive; later Drives do nothing."""
    path = _write(tmp_path, _CORRIDOR)
    cliff_s = 6.0
    script, port = _play(path, f"&cliff_at={cliff_s}")
    try:
        port.clock.sleep(script.predicted.duration_s + 2.0)
        moving = [row.time_s for row in port.sim.trace if row.left_mps != 0.0 or row.right_mps != 0.0]
        assert port.sim.mode == 1
        assert script.predicted.duration_s > cliff_s + 5.0  # the script itself would have driven on
        # The wheels were still turning at the cliff and stopped right after it: at most the ramp down
        # from 0.5 m/s at the motors' 1.5 m/s² (measured: last moving tick 0.135 s after the cliff).
        assert moving and cliff_s <= moving[-1] <= cliff_s + 0.5 / 1.5 + 0.03
    finally:
        port.close()


#: A robot whose wheels are off nominal (ground/encoder travel, true axle / nominal), as a profile holds.
_WHEELS = {"scale_left": 1.025, "scale_right": 0.98, "base_scale": 1.03}


@pytest.mark.parametrize("calibrated", [False, True], ids=["nominal-script", "profile-script"])
def test_a_profile_script_drives_the_calibrated_wheels_to_the_goal(calibrated: bool, tmp_path: Path) -> None:
    """With the profile's wheel scales and axle the script ends within the tolerance on the robot that has
    them (ground truth); compiled for nominal wheels the same robot ends well off the goal."""
    path = _write(tmp_path, _BOX)
    mission = load_mission(path)
    plan = plan_from_dict(plan_to_dict(plan_mission(mission)), str(path))
    base = _WHEELS["base_scale"] * FirmwareModel().wheel_base_m
    wheels = {"scale_left": _WHEELS["scale_left"], "scale_right": _WHEELS["scale_right"]}
    wheels["wheel_base_m"] = base
    firmware = replace(SIM_FIRMWARE, **wheels) if calibrated else SIM_FIRMWARE
    script = compile_plan(plan, ScriptOptions(firmware=firmware))
    extra = "".join(f"&{key}={value}" for key, value in _WHEELS.items())
    port = _sim(path, script.start_pose, extra)
    try:
        upload_script(port, script.body, play=True)
        outcome = simulated_outcome(port, script)
    finally:
        port.close()
    error = math.hypot(outcome.x_m - script.goal[0], outcome.y_m - script.goal[1])
    if calibrated:
        assert error < 0.03, error  # issue 15: ≤ 3 cm with a profile
        assert not outcome.touched
    else:
        assert error > 0.10, error
