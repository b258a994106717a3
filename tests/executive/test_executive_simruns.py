"""Shared harness for the executive's simulator runs: plan once per mission, run on createsim://.

Missions: every missions/*.yaml plus two small rooms embedded here (so the suite means something even
before the example missions exist).
"""

from __future__ import annotations

import functools
import math
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import serial
import yaml

import create_vc  # noqa: F401 - registers createsim://
from create_vc.braking import braking_distance
from create_vc.driver import Create
from create_vc.executive import ReferencePath, RunOptions, RunResult, execute
from create_vc.executive.executive import start_pose
from create_vc.executive.telemetry import RunLog
from create_vc.mission import Mission, load_mission
from create_vc.planner.workspace import Workspace
from tests.support.missions import robot_dict

ROOT = Path(__file__).resolve().parents[2]

EMBEDDED = {
    "exec-two-boxes": {
        "robot": robot_dict("create2"),
        "world": {
            "boundary": [[0, 0], [4, 0], [4, 3], [0, 3]],
            "obstacles": [
                [[1, 1], [1.6, 1], [1.6, 2], [1, 2]],
                [[2.4, 0.8], [3.0, 0.8], [3.0, 1.6], [2.4, 1.6]],
            ],
        },
        "start": {"x": 0.4, "y": 0.4, "heading": 0},
        "goal": {"x": 3.6, "y": 2.6},
    },
    "exec-corridor-create1": {
        "robot": {
            "model": "create1",
            "radius": 0.17,
            "max_speed": 0.4,
            "accel": 0.15,
            "decel": 0.1,
            "reaction_time": 0.05,
            "min_turn_radius": 0.3,
        },
        "world": {
            "boundary": [[0, 0], [3.5, 0], [3.5, 2.0], [0, 2.0]],
            "obstacles": [[[1.2, 0.0], [1.6, 0.0], [1.6, 1.2], [1.2, 1.2]]],
        },
        "start": {"x": 0.4, "y": 0.4},
        "goal": {"x": 3.0, "y": 0.4},
    },
}

_TMP = Path(tempfile.mkdtemp(prefix="create-vc-exec-tests-"))


def mission_paths() -> list[Path]:
    paths = sorted((ROOT / "missions").glob("*.yaml"))
    for name, data in EMBEDDED.items():
        path = _TMP / f"{name}.yaml"
        if not path.exists():
            path.write_text(yaml.safe_dump({"name": name, **data}), encoding="utf-8")
        paths.append(path)
    return paths


@functools.cache
def planned(path: str) -> tuple[Mission, dict[str, Any], ReferencePath]:
    """The mission, its plan in file form and the reference path, planned once per test session."""
    from create_vc.plan_file import plan_to_dict
    from create_vc.planner import plan_mission

    mission = load_mission(path)
    plan = plan_to_dict(plan_mission(mission))
    return mission, plan, ReferencePath.from_plan_dict(plan, source=path)


class SimRun:
    """One run's outcome plus the simulator for ground-truth checks."""

    def __init__(
        self,
        result: RunResult,
        port: Any,
        create: Create,
        mission: Mission,
        ref: ReferencePath,
        log_path: Path | None,
        path: str = "",
    ) -> None:
        self.path = path
        self.result, self.port, self.sim, self.create = result, port, port.sim, create
        self.mission, self.ref, self.log_path = mission, ref, log_path

    def truth_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        trace = self.sim.trace
        t = np.array([row.time_s for row in trace])
        xy = np.array([[row.x_m, row.y_m] for row in trace])
        v = np.array([row.speed_mps for row in trace])  # the body's true speed over ground
        return t, xy, v

    def worst_braking_violation(self) -> float:
        """max over the true trace of d(true speed) − clearance(true pose) (≤ 0.01 is the requirement)."""
        _, xy, v = self.truth_arrays()
        clearance = Workspace.from_mission(self.mission).clearance(xy)
        robot = self.mission.robot
        d = braking_distance(v, robot.decel_mps2, robot.reaction_time_s)
        return float(np.max(d - clearance))

    def truth_path_error(self) -> float:
        """max over the true trace of the distance to the planned path (m)."""
        from create_vc.executive.report import polyline_distance

        _, xy, _ = self.truth_arrays()
        planned_xy = np.array([[row[1], row[2]] for row in planned(self.path)[1]["samples"]], dtype=float)
        return float(polyline_distance(xy, planned_xy).max())

    def truth_goal_error(self) -> float:
        truth = self.sim.truth
        return math.hypot(truth.x_m - self.mission.goal.x_m, truth.y_m - self.mission.goal.y_m)

    def wheel_targets(self) -> tuple[float, float]:
        return self.sim.physics.target_left, self.sim.physics.target_right


def run_on_sim(
    path: str | Path,
    sim_opts: str = "",
    *,
    calibrate: tuple[float, float] = (1.0, 1.0),
    options: RunOptions | None = None,
    log_path: Path | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
    seed: int = 1,
    hook: Callable[[dict[str, Any], Any, Create], None] | None = None,
    model: str | None = None,
) -> SimRun:
    """Run the mission's plan on createsim:// (on ``model``, default the mission's robot), lockstep."""
    mission, _, ref = planned(str(path))
    model = model or mission.robot.model
    heading = math.degrees(start_pose(mission, ref).heading_rad)
    url = (
        f"createsim://?model={model}&mission={path}&seed={seed}"
        f"&start={mission.start.x_m},{mission.start.y_m},{heading}" + (f"&{sim_opts}" if sim_opts else "")
    )
    baud = 115200 if model == "create2" else 57600
    port = serial.serial_for_url(url, baudrate=baud, timeout=0.1)
    create = Create(port, model, left_scale=calibrate[0], right_scale=calibrate[1])
    if hook is not None:  # a progress callback that can reach into the port and the driver
        progress = functools.partial(hook, port=port, create=create)  # type: ignore[call-arg]
    with RunLog(log_path) as log:
        result = execute(
            create,
            ref,
            mission,
            clearance_at=Workspace.from_mission(mission).clearance_at,
            options=options,
            log=log,
            progress=progress,
        )
    return SimRun(result, port, create, mission, ref, log_path, str(path))
