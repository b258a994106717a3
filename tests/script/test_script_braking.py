"""The braking constraint of compiled scripts on every repository mission (Create 1), predicted and simulated.

For each mission in missions/ (its robot switched to a Create 1), the compiled script must

- command no step faster than the plan over the stretch it governs, except on a ramp from/to a rest
  point, and there no faster than the braking limit d⁻¹(c − path allowance) (the documented rule);
- keep c(q) ≥ d(v) at every tick of its predicted motion on the compiler's firmware model;
- keep c(q) ≥ d(v) − 1 cm along the simulator's ground truth (createsim://?model=create1) when played.

The clearances and braking distances are recomputed here from the mission's workspace, not taken from
the compiler's own summary.
"""

from __future__ import annotations

import glob
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import serial

from create_vc.braking import braking_distance, stoppable_speed
from create_vc.mission import load_mission
from create_vc.plan_file import PlanFile, plan_from_dict, plan_to_dict
from create_vc.planner import plan_mission
from create_vc.planner.workspace import Workspace
from create_vc.script.compiler import CompiledScript, FirmwareModel, ScriptOptions, compile_plan, predict
from create_vc.script.upload import upload_script

REPO = Path(__file__).resolve().parents[2]
MISSIONS = sorted(glob.glob(str(REPO / "missions" / "*.yaml")))
#: The simulator's motors (create_vc.sim.physics default: 1.5 m/s²), and the CLI's default for a real robot.
SIM_FIRMWARE = FirmwareModel(accel_mps2=1.5, decel_bound_mps2=0.5)
DEFAULT_FIRMWARE = FirmwareModel()
SIM_TOLERANCE_M = 0.01


def _plan(path: str) -> PlanFile:
    mission = load_mission(path)
    mission = replace(mission, robot=replace(mission.robot, model="create1"))
    return plan_from_dict(plan_to_dict(plan_mission(mission)), path)


@pytest.fixture(scope="module", params=MISSIONS, ids=lambda p: Path(p).stem)
def plan(request: pytest.FixtureRequest) -> PlanFile:
    return _plan(request.param)


@pytest.fixture(scope="module")
def sim_script(plan: PlanFile) -> CompiledScript:
    """The mission compiled for the simulator's motors (every mission must compile: no refusal here)."""
    return compile_plan(plan, ScriptOptions(firmware=SIM_FIRMWARE))


def _margins(mission, xy: np.ndarray, v: np.ndarray) -> np.ndarray:
    ws = Workspace.from_mission(mission)
    return ws.clearance(xy) - braking_distance(v, mission.robot.decel_mps2, mission.robot.reaction_time_s)


@pytest.mark.parametrize("firmware", [SIM_FIRMWARE, DEFAULT_FIRMWARE], ids=["sim-1.5", "default-1.0"])
def test_predicted_motion_keeps_the_braking_constraint(
    plan: PlanFile, sim_script: CompiledScript, firmware: FirmwareModel
) -> None:
    script = sim_script if firmware == SIM_FIRMWARE else compile_plan(plan, ScriptOptions(firmware=firmware))
    assert script.predicted.min_braking_margin_m >= 0.0
    # Recomputed independently from a fresh replay of the bytes.
    again = predict(script.body, script.start_pose, script.mission, firmware)
    rows = again.samples
    assert float(np.min(_margins(script.mission, rows[:, 1:3], rows[:, 4]))) >= 0.0
    assert len(script.body) <= 100


def test_steps_stay_under_the_plan_except_on_rest_ramps(sim_script: CompiledScript) -> None:
    options = ScriptOptions(firmware=SIM_FIRMWARE)  # the options sim_script was compiled with
    script = sim_script
    compiled = script.plan  # the plan actually compiled (a re-fit when the input did not fit)
    mission = compiled.mission
    xy = compiled.samples[:, 1:3]
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))))
    v = compiled.samples[:, 4]
    rests = s[v <= 1e-9]
    clearance = Workspace.from_mission(mission).clearance(xy)
    allowance = np.minimum(options.path_allowance_m, 0.5 * np.maximum(clearance, 0.0))
    robot = mission.robot
    braking_limit = stoppable_speed(clearance - allowance, robot.decel_mps2, robot.reaction_time_s)
    drives = [stp for stp in script.steps if stp.kind == "drive"]
    assert drives
    for stp in drives:
        inside = (s >= stp.s_start_m - 1e-9) & (s <= stp.s_end_m + 1e-9)
        above = inside & (v < stp.speed_mps - 1e-9)
        if not np.any(above):
            continue  # never above the plan over this step's stretch
        # Above the plan only where the plan is still ramping from (or already ramping to) a rest point ...
        reach = stp.speed_mps**2 / (2.0 * mission.robot.accel_mps2) + 0.05
        near_rest = np.min(np.abs(s[above][:, None] - rests[None, :]), axis=1) <= reach
        assert np.all(near_rest), (stp, s[above][~near_rest][:3])
        # ... and there within the braking limit with the path allowance (1 mm/s: the grid's rounding).
        assert stp.speed_mps <= float(np.min(braking_limit[above])) + 1e-3


def test_simulated_run_keeps_the_braking_constraint(plan: PlanFile, sim_script: CompiledScript) -> None:
    script = sim_script
    x, y, h = script.start_pose
    mission_path = plan.source
    # accel=1.5: the motors SIM_FIRMWARE describes, not the spec default.
    url = (
        f"createsim://?model=create1&mission={mission_path}&seed=1&start={x!r},{y!r},{math.degrees(h)!r}"
        f"&accel={SIM_FIRMWARE.accel_mps2}"
    )
    port = serial.serial_for_url(url, baudrate=57600, timeout=0.1)
    try:
        sim = port.sim
        upload_script(port, script.body, play=True)
        started = sim.truth.time_s
        port.clock.sleep(script.predicted.duration_s + 2.0)
        trace = [row for row in sim.trace if row.time_s >= started]
    finally:
        port.close()
    xy = np.array([(row.x_m, row.y_m) for row in trace])
    v = np.array([0.5 * (row.left_mps + row.right_mps) for row in trace])
    assert v.max() > 0.1  # it did drive
    margin = _margins(script.mission, xy, np.abs(v))
    assert float(np.min(margin)) >= -SIM_TOLERANCE_M
    assert not any(row.in_contact for row in trace)
