"""Calibration benchmark: true goal error and true braking margin before and after `create-vc calibrate`.

For each model (Create 2, Create 1) and each of ``--robots`` simulated robots with unknown errors drawn
uniformly (seeded): wheel scales and wheel base within ±3 % (invisible to the encoders), motor gains
within ±3 %, slip 0.005 per wheel per tick, 15 ms command latency:

1. the robot is calibrated on the simulator (session.calibrate, ground truth as the measurement, with
   ``--runs`` rounds of squares of ``--side-create2`` (default 3 m: a ratio error's bend grows with the
   side squared, and the long missions need the ratio to 2e-5) or ``--side-create1`` (default 1 m: a
   Create 1's truncated angle reads make longer squares worse, not better));
2. every mission in missions/ is driven twice on that robot: "before" with the nominal odometry and the
   plan `create-vc run` makes without a profile, "after" with the profile's odometry and the plan made
   under the profile's safety model (what `run --robot` does);
3. "perfect" drives it once more with the true wheel parameters in the odometry: the floor that slip
   noise alone leaves, which no calibration can beat.

Columns: true final distance to the goal and the true braking margin, min over the true trace of
clearance(true pose) − d(true speed) with the mission's decel and reaction time (≥ 0: the robot could
always have stopped before an obstacle). Goals (issue 15): after calibration ≤ 2 cm on a Create 2,
≤ 5 cm on a Create 1, margin ≥ 0.

The script part: the paper experiment compiled as a Create 1 OI script and played on simulated Create 1
motors of 0.5 to 3 m/s², compiled for the default 1.0 m/s² and for the motor acceleration that
calibrate's motor test measured on those motors (with a 2 % motor gain, slip and latency). Goal ≤ 3 cm.
Then, for each calibrated Create 1 robot (its unknown wheel scales and base, slip), the same script
compiled for nominal wheels and with the robot's profile (`upload --robot`: its wheel scales and axle,
script.firmware.WheelMap, and its measured motor acceleration), played on that robot. Its motor gains are
left out there: a script is open loop, a steady servo error bends its path (3 % between the wheels is
0.12 rad per metre), and calibrate does not measure gains; the closed-loop runs above correct them.

    .venv/bin/python tools/bench_calibration.py [--robots N] [--runs N] [--models create2,create1]
        [--side-create2 M] [--side-create1 M] [--seed N] [--no-script]
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import serial

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from create_vc.braking import braking_distance  # noqa: E402
from create_vc.calibration.measure import sim_measure  # noqa: E402
from create_vc.calibration.session import calibrate, mark_ahead_m  # noqa: E402
from create_vc.driver import Create  # noqa: E402
from create_vc.executive import ReferencePath, execute  # noqa: E402
from create_vc.executive.executive import start_pose  # noqa: E402
from create_vc.mission import Mission, load_mission  # noqa: E402
from create_vc.plan_file import plan_to_dict  # noqa: E402
from create_vc.planner import plan_mission  # noqa: E402
from create_vc.planner.workspace import Workspace  # noqa: E402
from create_vc.robot_profile import RobotProfile, safety_model  # noqa: E402
from firmware_protocol.robot_spec import robot_spec  # noqa: E402

GOALS_M = {"create2": 0.02, "create1": 0.05}
SCRIPT_GOAL_M = 0.03
NOISE = "slip=0.005&latency=0.015"


@dataclass(frozen=True)
class TrueRobot:
    scale_left: float
    scale_right: float
    base_scale: float
    gain_left: float
    gain_right: float

    def sim_opts(self) -> str:
        return (
            f"scale_left={self.scale_left:.5f}&scale_right={self.scale_right:.5f}&"
            f"base_scale={self.base_scale:.5f}&gain_left={self.gain_left:.5f}&"
            f"gain_right={self.gain_right:.5f}&{NOISE}"
        )


def draw(rng: np.random.Generator) -> TrueRobot:
    values = rng.uniform(0.97, 1.03, size=5)
    return TrueRobot(*(float(v) for v in values))


def _port(
    model: str, opts: str, seed: int, mission: str | None = None, start: str | None = None
) -> serial.SerialBase:
    url = f"createsim://?model={model}&seed={seed}&{opts}"
    if mission is not None:
        url += f"&mission={mission}"
    if start is not None:
        url += f"&start={start}"
    return serial.serial_for_url(url, baudrate=robot_spec(model).default_baud, timeout=0.1)


def calibrated(model: str, robot: TrueRobot, seed: int, side: float, runs: int) -> RobotProfile:
    port = _port(model, robot.sim_opts(), seed)
    create = Create(port, model)
    create.connect()
    try:
        measure, place = sim_measure(port.sim, mark_ahead_m(model))
        return calibrate(
            create, side_m=side, runs=runs, measure=measure, place=lambda _p, _n: place()
        ).profile
    finally:
        create.close()


def drive(
    path: Path,
    mission: Mission,
    model: str,
    robot: TrueRobot,
    seed: int,
    odometry: tuple[float, float, float] | None,
    profile: RobotProfile | None,
) -> tuple[str, float, float]:
    """One run: (outcome, true goal error m, true braking margin m)."""
    if profile is not None:
        plan = plan_mission(mission, safety=safety_model(mission.robot, profile))
    else:
        plan = plan_mission(mission)
    ref = ReferencePath.from_plan_dict(plan_to_dict(plan), source=str(path))
    heading = math.degrees(start_pose(mission, ref).heading_rad)
    port = _port(
        model, robot.sim_opts(), seed, str(path), f"{mission.start.x_m},{mission.start.y_m},{heading}"
    )
    left, right, base = odometry if odometry is not None else (1.0, 1.0, None)
    accel = profile.motor_accel_mps2 if profile is not None and odometry is not None else None
    create = Create(
        port, model, left_scale=left, right_scale=right, wheel_base_m=base, wheel_accel_mps2=accel
    )
    workspace = Workspace.from_mission(mission)
    result = execute(create, ref, mission, clearance_at=workspace.clearance_at)
    trace = port.sim.trace
    xy = np.array([[t.x_m, t.y_m] for t in trace])
    v = np.array([t.speed_mps for t in trace])
    margin = float(
        np.min(
            workspace.clearance(xy)
            - braking_distance(v, mission.robot.decel_mps2, mission.robot.reaction_time_s)
        )
    )
    truth = port.sim.truth
    error = math.hypot(truth.x_m - mission.goal.x_m, truth.y_m - mission.goal.y_m)
    outcome = "goal" if result.exit_code == 0 else (result.stop_code or "stop")
    return outcome, error, margin


def measured_accel(accel: float, seed: int) -> float:
    """The motor test (calibration/motor.py) on a simulated Create 1 with these motors and the noise."""
    from create_vc.calibration.session import motor_test

    port = _port("create1", f"accel={accel}&gain_left=1.02&{NOISE}", seed)
    create = Create(port, "create1")
    create.connect()
    try:
        return motor_test(create, lambda _p, _n: None).accel_mps2
    finally:
        create.close()


def script_rows(accels: list[float], seed: int) -> list[tuple[float, float, float, float]]:
    """(motor accel, measured accel, goal error compiled for 1.0 m/s², goal error with the measured)."""
    from create_vc.cli.run import load_run_input
    from create_vc.cli.upload import _sim_port
    from create_vc.script import FirmwareModel, ScriptOptions, compile_plan, simulated_outcome, upload_script

    path = ROOT / "missions" / "paper_experiment.yaml"
    plan = load_run_input(path).plan
    rows = []
    for accel in accels:
        measured = measured_accel(accel, seed)
        errors = []
        for assumed in (robot_spec("create1").wheel_accel_mps2, measured):
            firmware = FirmwareModel.for_motors(assumed)
            compiled = compile_plan(plan, ScriptOptions(firmware=firmware))
            port = _sim_port(compiled.mission, compiled.start_pose, False, f"accel={accel}")
            upload_script(port, compiled.body, play=True, wake=True)
            outcome = simulated_outcome(port, compiled)
            gx, gy = compiled.goal
            errors.append(math.hypot(outcome.x_m - gx, outcome.y_m - gy))
            port.close()
        rows.append((accel, measured, errors[0], errors[1]))
    return rows


def profile_script_rows(
    robots: list[tuple[TrueRobot, RobotProfile]], seed: int
) -> list[tuple[float, float]]:
    """(goal error compiled for nominal wheels, with the profile) of the paper experiment's script on each
    calibrated Create 1 robot (its true wheels and noise, exact motor gains), both for the measured accel."""
    from create_vc.cli.run import load_run_input
    from create_vc.cli.upload import _sim_port
    from create_vc.script import FirmwareModel, ScriptOptions, compile_plan, simulated_outcome, upload_script
    from create_vc.script.firmware import WheelMap

    path = ROOT / "missions" / "paper_experiment.yaml"
    rows = []
    for robot, profile in robots:
        plan = load_run_input(path, profile=profile).plan
        accel = profile.motor_accel_mps2 or robot_spec("create1").wheel_accel_mps2
        wheels = WheelMap(profile.wheel_scale_left, profile.wheel_scale_right, profile.wheel_base_m)
        errors = []
        for firmware in (FirmwareModel.for_motors(accel), FirmwareModel.for_motors(accel, wheels)):
            compiled = compile_plan(plan, ScriptOptions(firmware=firmware))
            opts = f"{replace(robot, gain_left=1.0, gain_right=1.0).sim_opts()}&seed={seed}"
            port = _sim_port(compiled.mission, compiled.start_pose, False, opts)
            upload_script(port, compiled.body, play=True, wake=True)
            outcome = simulated_outcome(port, compiled)
            gx, gy = compiled.goal
            errors.append(math.hypot(outcome.x_m - gx, outcome.y_m - gy))
            port.close()
        rows.append((errors[0], errors[1]))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--robots", type=int, default=3)
    parser.add_argument("--side-create2", type=float, default=3.0, help="square side on the Create 2, m")
    parser.add_argument("--side-create1", type=float, default=1.0, help="square side on the Create 1, m")
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--models", default="create2,create1")
    parser.add_argument("--seed", type=int, default=15)
    parser.add_argument("--no-script", action="store_true")
    args = parser.parse_args()
    paths = sorted((ROOT / "missions").glob("*.yaml"))
    rng = np.random.default_rng(args.seed)
    sides = {"create2": args.side_create2, "create1": args.side_create1}
    print(
        f"calibration: squares of {sides['create2']:g} m (Create 2), {sides['create1']:g} m (Create 1), "
        f"{args.runs} rounds + verification; unknown errors ±3 %, {NOISE}"
    )
    head = (
        f"{'model':<8}{'robot':<6}{'mission':<18}{'before':>16}{'after':>16}{'perfect':>16}"
        "    (true goal error / true braking margin)"
    )
    create1_robots: list[tuple[TrueRobot, RobotProfile]] = []
    for model in [m.strip() for m in args.models.split(",") if m.strip()]:
        print()
        print(head)
        print("-" * len(head))
        worst_after, worst_margin, worst_perfect = 0.0, math.inf, 0.0
        for index in range(args.robots):
            robot = draw(rng)
            seed = args.seed * 100 + index
            profile = calibrated(model, robot, seed, sides[model], args.runs)
            if model == "create1":
                create1_robots.append((robot, profile))
            nominal = robot_spec(model).wheel_base_m
            print(
                f"{model:<8}{index:<6}true  L {robot.scale_left:.4f} R {robot.scale_right:.4f} base "
                f"{robot.base_scale * nominal * 1000:.1f} mm; profile L {profile.wheel_scale_left:.4f} R "
                f"{profile.wheel_scale_right:.4f} base {profile.wheel_base_m * 1000:.1f} mm, "
                f"m(s) = {profile.margin_base_m * 1000:.0f} mm + {profile.margin_per_m * 100:.2f} %"
            )
            true_odometry = (robot.scale_left, robot.scale_right, robot.base_scale * nominal)
            for path in paths:
                mission = load_mission(path)
                mission = replace(mission, robot=replace(mission.robot, model=model))
                cells = []
                b = drive(path, mission, model, robot, seed, None, None)
                a = drive(
                    path,
                    mission,
                    model,
                    robot,
                    seed,
                    (profile.wheel_scale_left, profile.wheel_scale_right, profile.wheel_base_m),
                    profile,
                )
                p = drive(path, mission, model, robot, seed, true_odometry, profile)
                for outcome, error, margin in (b, a, p):
                    tag = "" if outcome == "goal" else outcome[:4] + " "
                    cells.append(f"{tag}{error * 100:5.1f}/{margin * 100:5.1f}cm")
                worst_after = max(worst_after, a[1] if a[0] == "goal" else math.inf)
                worst_margin = min(worst_margin, a[2])
                worst_perfect = max(worst_perfect, p[1])
                print(f"{'':<14}{path.stem[:17]:<18}{cells[0]:>16}{cells[1]:>16}{cells[2]:>16}")
        goal = GOALS_M[model]
        if math.isfinite(worst_after):
            verdict = (
                f"worst true goal error {worst_after * 100:.1f} cm (goal ≤ {goal * 100:.0f} cm: "
                f"{'met' if worst_after <= goal else 'NOT met'}, {worst_after / goal:.1f}x the goal)"
            )
        else:
            verdict = f"a run stopped short of the goal (goal ≤ {goal * 100:.0f} cm: NOT met)"
        print(
            f"{model}: after calibration {verdict}, worst true braking margin {worst_margin * 100:.1f} cm "
            f"({'met' if worst_margin >= 0 else 'NOT met'}); with the true parameters (what slip and the "
            f"odometry leave) worst {worst_perfect * 100:.1f} cm"
        )
    if not args.no_script:
        print()
        print("Create 1 OI script, paper experiment: true goal error by the motors' acceleration")
        print(f"{'motor accel':>12}{'measured':>10}{'compiled 1.0':>14}{'with profile':>14}")
        worst = 0.0
        for accel, measured, default, profiled in script_rows([0.5, 0.75, 1.0, 1.5, 2.0, 3.0], args.seed):
            worst = max(worst, profiled)
            print(f"{accel:>10.2f}  {measured:>8.2f}  {default * 100:>10.1f}cm{profiled * 100:>12.1f}cm")
        print(
            f"with the measured motor acceleration: worst {worst * 100:.1f} cm "
            f"(goal ≤ {SCRIPT_GOAL_M * 100:.0f} cm: {'met' if worst <= SCRIPT_GOAL_M else 'NOT met'})"
        )
    if not args.no_script and create1_robots:
        print()
        print("Create 1 OI script, paper experiment, each calibrated Create 1 (true wheels, slip, no gains)")
        print(f"{'robot':>6}{'nominal wheels':>16}{'with profile':>14}")
        worst = 0.0
        for index, (nominal_err, profiled) in enumerate(profile_script_rows(create1_robots, args.seed)):
            worst = max(worst, profiled)
            print(f"{index:>6}{nominal_err * 100:>14.1f}cm{profiled * 100:>12.1f}cm")
        print(
            f"with the profile's wheels: worst {worst * 100:.1f} cm "
            f"(goal ≤ {SCRIPT_GOAL_M * 100:.0f} cm: {'met' if worst <= SCRIPT_GOAL_M else 'NOT met'})"
        )


if __name__ == "__main__":
    main()
