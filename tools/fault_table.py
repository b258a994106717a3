"""Fault table: seeded runs with host-byte faults, classified by what really happened to the robot.

Each run drives a planned mission on the simulator (lockstep, deterministic per seed) with either
``in_corrupt_rate`` or ``in_drop_rate`` (host-to-robot bytes) set to a rate in 0.001-0.01, then lets the
simulator run on for a second with no host and reads its ground truth (true wheel speeds). Outcomes:

- ``goal``: exit 0, the robot at rest;
- ``stopped``: exit 1 (a safety stop, e.g. "the robot is not obeying"), the robot at rest;
- ``refused``: exit 3 before the loop (the link too poor to connect), the robot at rest;
- ``warned``: exit 3 saying "the robot may still be moving" (moving or not);
- ``BAD``: the robot moving while the run did not say it may be (the failure this table hunts).

Usage: ``python -m tools.fault_table --runs 200 [--model create1|create2|both] [--first-seed 0]``.
Prints the table (fault, runs, outcome counts) and the BAD seeds to reproduce.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import serial
import yaml

import create_vc  # noqa: F401 - registers createsim://
from create_vc.driver import Create
from create_vc.errors import CreateVcError
from create_vc.executive import ReferencePath, RunOptions, execute
from create_vc.executive.executive import start_pose
from create_vc.mission import Mission, load_mission, mission_to_dict
from create_vc.planner.workspace import Workspace

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions" / "paper_experiment.yaml"
RATES = (0.001, 0.002, 0.005, 0.01)
FAULTS = ("in_corrupt_rate", "in_drop_rate")
OUTCOMES = ("goal", "stopped", "refused", "warned", "BAD")
#: A true wheel speed above this (m/s) after the run counts as moving.
MOVING_MPS = 1e-3


@dataclass(frozen=True)
class Outcome:
    model: str
    seed: int
    fault: str
    rate: float
    kind: str
    exit_code: int
    message: str
    wheels_mps: tuple[float, float]


def _mission_for(model: str, folder: Path) -> tuple[Path, Mission, ReferencePath]:
    """The fault mission on ``model`` (written beside the run), planned once."""
    from create_vc.plan_file import plan_to_dict
    from create_vc.planner import plan_mission

    data = mission_to_dict(load_mission(MISSION))
    data["robot"]["model"] = model  # type: ignore[index]
    path = folder / f"fault-{model}.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    mission = load_mission(path)
    plan = plan_to_dict(plan_mission(mission))
    return path, mission, ReferencePath.from_plan_dict(plan, source=str(path))


def run_one(model: str, path: Path, mission: Mission, ref: ReferencePath, seed: int) -> Outcome:
    """One seeded run: the fault and rate follow from the seed; classify the truth afterwards."""
    fault = FAULTS[seed % len(FAULTS)]
    rate = RATES[(seed // len(FAULTS)) % len(RATES)]
    heading = math.degrees(start_pose(mission, ref).heading_rad)
    url = (
        f"createsim://?model={model}&mission={path}&seed={seed}&{fault}={rate}"
        f"&start={mission.start.x_m},{mission.start.y_m},{heading}"
    )
    port = serial.serial_for_url(url, baudrate=115200 if model == "create2" else 57600, timeout=0.1)
    sim = port.sim
    create = Create(port, model)
    try:
        clearance_at = Workspace.from_mission(mission).clearance_at
        result = execute(create, ref, mission, clearance_at=clearance_at, options=RunOptions())
        code, message = result.exit_code, result.message()
    except CreateVcError as error:
        code, message = error.exit_code, str(error)
    sim.run_until(sim.time_s + 1.0)  # no host any more: whatever the robot obeys now, it keeps doing
    truth = sim.truth
    wheels = (truth.left_mps, truth.right_mps)
    moving = max(abs(w) for w in wheels) > MOVING_MPS
    warned = code == 3 and "may still be moving" in message
    if warned:
        kind = "warned"
    elif moving:
        kind = "BAD"
    elif code == 0:
        kind = "goal"
    elif code == 1:
        kind = "stopped"
    else:
        kind = "refused"
    return Outcome(model, seed, fault, rate, kind, code, " ".join(message.split()), wheels)


def table(outcomes: list[Outcome]) -> str:
    """The fault table: one row per model and fault, the outcome counts."""
    rows = ["| model | fault | runs | " + " | ".join(OUTCOMES) + " |", "|" + "---|" * (3 + len(OUTCOMES))]
    keys = sorted({(o.model, o.fault) for o in outcomes})
    for model, fault in keys:
        group = [o for o in outcomes if o.model == model and o.fault == fault]
        counts = Counter(o.kind for o in group)
        cells = " | ".join(str(counts.get(kind, 0)) for kind in OUTCOMES)
        rows.append(f"| {model} | {fault} 0.001-0.01 | {len(group)} | {cells} |")
    counts = Counter(o.kind for o in outcomes)
    cells = " | ".join(str(counts.get(kind, 0)) for kind in OUTCOMES)
    rows.append(f"| all | all | {len(outcomes)} | {cells} |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=40, help="seeded runs per model")
    parser.add_argument("--model", choices=("create1", "create2", "both"), default="both")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--verbose", action="store_true", help="one line per run")
    args = parser.parse_args(argv)
    models = ("create1", "create2") if args.model == "both" else (args.model,)
    outcomes: list[Outcome] = []
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="create-vc-faults-") as folder:
        for model in models:
            path, mission, ref = _mission_for(model, Path(folder))
            for seed in range(args.first_seed, args.first_seed + args.runs):
                outcome = run_one(model, path, mission, ref, seed)
                outcomes.append(outcome)
                if args.verbose or outcome.kind == "BAD":
                    print(
                        f"{model} seed {seed} {outcome.fault}={outcome.rate}: {outcome.kind} "
                        f"(exit {outcome.exit_code}, wheels {outcome.wheels_mps[0]:.3f}/"
                        f"{outcome.wheels_mps[1]:.3f} m/s) {outcome.message[:160]}",
                        file=sys.stderr,
                        flush=True,
                    )
    print(table(outcomes))
    bad = [o for o in outcomes if o.kind == "BAD"]
    print(f"\n{len(outcomes)} runs in {time.perf_counter() - started:.0f} s; BAD: {len(bad)}")
    for o in bad:
        print(f"  BAD: {o.model} seed {o.seed} {o.fault}={o.rate}: exit {o.exit_code}: {o.message}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
