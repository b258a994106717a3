"""Re-planning benchmark: missions with 1–3 boxes the map does not hold, placed on the planned route.

Each scenario is a shipped mission (missions/*.yaml) or a random room (tools/bench_plan.random_mission),
planned once on its own map; then 1, 2 or 3 square boxes (0.2–0.35 m) are put on the planned route
(at least 1 m apart along it, 0.6 m or more from start and goal, off the known obstacles) and the plan
is driven on createsim:// with the boxes in the simulated room only, by a Create 1 and a Create 2, with
the early warning and ``--replan`` (create_vc/executive/early_warning.py, replan.py). The same mission
with the boxes in its map is planned ("informed": a plan that knew the boxes) and driven too.

Columns, from the simulator's ground truth (its trace), never from the executive's own figures:

- ``goal``: runs that reached the goal (exit 0 and true final position within 0.1 m).
- ``seen first``: of the boxes the robot met (touched or detected), the share detected by a proximity
  sensor (an early_warning sighting within 0.2 m of the box) before any contact with it.
- ``contacts``, ``max v_c``: contacts with a box and the largest true speed just before one.
- ``replans``: re-plans per run (mean, max).
- ``time/informed``: travel time over the informed plan's time (median, max) and over the informed
  run's time (median).
- ``brake``: the worst of d(true speed) − clearance to the *known* map over the true trace (≤ 0: the
  braking rule kept against what the plan knew; the truth carries dead-reckoning drift, so the
  executive's tests allow 1 cm).

Goals (issue 18): ≥ 95 % reach the goal on both models; Create 2: ≥ 80 % of the boxes met are seen
before contact and every contact at ≤ 0.1 m/s; time ≤ 1.3 × the informed plan; no braking violation.

    .venv/bin/python tools/bench_replan.py [--rooms N] [--seed S] [--models create1,create2] [--quick]
        [--only NAME] [--verbose] [--breakdown] [--no-informed-run]

``--breakdown`` adds where each run's time beyond the informed plan went (Breakdown) and the median
shares; ``--only`` and ``--models`` run a subset of the same runs (each run's boxes come from its own
generator, seeded by the seed, the scenario, the model and the box count).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import serial
from shapely.geometry import Point as SPoint
from shapely.geometry import Polygon, box

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from create_vc.braking import braking_distance  # noqa: E402
from create_vc.driver import Create  # noqa: E402
from create_vc.errors import CreateVcError  # noqa: E402
from create_vc.executive import ReferencePath, execute  # noqa: E402
from create_vc.executive.early_warning import EarlyWarning  # noqa: E402
from create_vc.executive.executive import start_pose  # noqa: E402
from create_vc.executive.replan import ReplanConfig, Replanner  # noqa: E402
from create_vc.executive.telemetry import RunLog  # noqa: E402
from create_vc.mission import Mission, World, load_mission, mission_to_dict  # noqa: E402
from create_vc.plan_file import PlanFile, plan_file_of  # noqa: E402
from create_vc.planner import plan_mission  # noqa: E402
from create_vc.planner.workspace import Workspace  # noqa: E402
from create_vc.sim.world import box_polygon  # noqa: E402
from firmware_protocol.robot_spec import robot_spec  # noqa: E402

Box = tuple[float, float, float, float]
#: The models, in the order that seeds their runs' box generators.
MODELS = ("create1", "create2")


@dataclass
class Outcome:
    name: str
    model: str
    boxes: int
    reached: bool
    met: int
    seen_first: int
    contact_speeds: list[float]
    replans: int
    time_s: float
    informed_plan_s: float
    informed_run_s: float | None
    brake_m: float
    reason: str


class _Events(RunLog):
    """The run's events, each loop step's (time, phase, s), and the reference of every leg driven."""

    def __init__(self, first: ReferencePath) -> None:
        super().__init__(None)
        self.events: list[dict[str, Any]] = []
        self.steps: list[tuple[float, str, float]] = []
        self.legs: list[ReferencePath] = [first]

    def write(self, kind: str, **fields: Any) -> None:
        if kind == "event":
            self.events.append(dict(fields))
        elif kind == "step":
            self.steps.append((float(fields["t"]), str(fields["phase"]), float(fields.get("s", 0.0))))


class _Recording(Replanner):
    """A Replanner that keeps each new leg's reference in the log (for the time breakdown)."""

    def _plan(self, mission: Mission) -> Any:
        leg = super()._plan(mission)
        if isinstance(self.log, _Events):
            self.log.legs.append(leg.ref)
        return leg


@dataclass(frozen=True)
class Breakdown:
    """Where a run's time went beyond the informed plan's (s; the first three add up to the excess).

    ``tracking``: each leg's driven time over its plan's time for the part driven (the early warning's
    cap, the monitor, the stop); ``recovery``: from each stop to the next leg's first step (spin-down
    wait, back-off, confirmed stops); ``route``: the plan times of the parts driven over the informed
    plan's (the way to the box and back, the detour, each new leg's start turn and start from rest);
    ``start_turns``: of ``route``, the new legs' turns in place at their start; ``back_off_m``: the
    distance backed off."""

    tracking_s: float
    recovery_s: float
    route_s: float
    start_turns_s: float
    back_off_m: float


def breakdown(log: _Events, informed_plan_s: float) -> Breakdown:
    """Split a re-planned run's time (from the log's steps, legs and events) into Breakdown's parts."""
    cuts = [float(e["t"]) for e in log.events if e.get("event") == "replan" and "plan_time" in e]
    legs: list[list[tuple[float, str, float]]] = [[] for _ in range(len(cuts) + 1)]
    k = 0
    for step in log.steps:
        while k < len(cuts) and step[0] > cuts[k]:
            k += 1
        legs[k].append(step)
    tracking = recovery = route = turns = 0.0
    for k, (steps, ref) in enumerate(zip(legs, log.legs, strict=False)):
        if not steps:
            continue
        s_end = max((s for _, phase, s in steps if phase == "track"), default=0.0)
        plan_s = ref.travel_time_s if s_end >= ref.length_m - 0.02 else ref.plan_time_at(s_end)
        route += plan_s
        tracking += steps[-1][0] - steps[0][0] - plan_s
        if k > 0:
            turns += sum(b[0] - a[0] for a, b in zip(steps, steps[1:], strict=False) if a[1] == "align")
        if k + 1 < len(legs) and legs[k + 1]:
            recovery += legs[k + 1][0][0] - steps[-1][0]
    backed = sum(float(e["distance"]) for e in log.events if e.get("event") == "back_off")
    return Breakdown(tracking, recovery, route - informed_plan_s, turns, backed)


def planned(mission: Mission) -> PlanFile:
    return replace(plan_file_of(plan_mission(mission), mission.source), mission=mission)


def place_boxes(mission: Mission, plan: PlanFile, count: int, rng: np.random.Generator) -> list[Box] | None:
    """``count`` boxes centred near the planned path, apart along it, clear of the map, start and goal."""
    ref = ReferencePath.from_plan(plan)
    length = ref.length_m
    known = [Polygon(o) for o in mission.world.obstacles]
    ends = [SPoint(mission.start.x_m, mission.start.y_m), SPoint(mission.goal.x_m, mission.goal.y_m)]
    for _ in range(50):
        if length < 1.2 + 1.0 * count:
            return None
        s_values = sorted(rng.uniform(0.6, length - 0.6, count))
        if any(b - a < 1.0 for a, b in zip(s_values, s_values[1:], strict=False)):
            continue
        boxes: list[Box] = []
        for s in s_values:
            x, y, heading, _ = ref.at(float(s))
            half = float(rng.uniform(0.1, 0.175))
            off = float(rng.uniform(-0.05, 0.05))
            cx, cy = x - off * math.sin(heading), y + off * math.cos(heading)
            boxes.append((cx - half, cy - half, cx + half, cy + half))
        shapes = [box(*b) for b in boxes]
        room = Polygon(mission.world.boundary)
        if all(
            room.contains(s.buffer(0.05))
            and not any(s.buffer(0.05).intersects(k) for k in known)
            and all(s.distance(e) > mission.robot.radius_m + 0.45 for e in ends)
            for s in shapes
        ):
            return boxes
    return None


def drive(
    mission: Mission, plan: PlanFile, model: str, sim_boxes: list[Box], replan: bool, seed: int
) -> tuple[Any, Any, _Events, float]:
    """Drive ``plan`` on the simulator holding ``sim_boxes``: (result, simulator, log, CPU s)."""
    import tempfile

    import yaml

    ref = ReferencePath.from_plan(plan)
    heading = math.degrees(start_pose(mission, ref).heading_rad)
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as handle:
        yaml.safe_dump(mission_to_dict(mission), handle)
        path = handle.name
    opts = "".join(f"&box={','.join(f'{v:.4f}' for v in b)}" for b in sim_boxes)
    url = (
        f"createsim://?model={model}&mission={path}&seed={seed}"
        f"&start={mission.start.x_m},{mission.start.y_m},{heading}{opts}"
    )
    port = serial.serial_for_url(url, baudrate=robot_spec(model).default_baud, timeout=0.1)
    Path(path).unlink()
    create = Create(port, model)
    log = _Events(ref)
    watch = EarlyWarning.for_mission(mission, model, log=log)
    replanner = _Recording(mission, plan, watch, ReplanConfig(), log) if replan else None
    t0 = time.process_time()
    result = execute(
        create,
        ref,
        mission,
        clearance_at=Workspace.from_mission(mission).clearance_at,
        log=log,
        watch=watch,
        replanner=replanner,
    )
    return result, port.sim, log, time.process_time() - t0


def judge(
    name: str,
    mission: Mission,
    model: str,
    boxes: list[Box],
    result: Any,
    sim: Any,
    events: list[dict[str, Any]],
    informed_plan_s: float,
    informed_run_s: float | None,
) -> Outcome:
    trace = sim.trace
    radius = mission.robot.radius_m
    shapes = [box(*b) for b in boxes]
    first_contact: dict[int, float] = {}
    speeds: list[float] = []
    for i in range(1, len(trace)):
        row, before = trace[i], trace[i - 1]
        if row.in_contact and not before.in_contact:
            p = SPoint(row.x_m, row.y_m)
            hit = [k for k, s in enumerate(shapes) if s.distance(p) <= radius + 0.003]
            if hit:
                speeds.append(before.speed_mps)
                for k in hit:
                    first_contact.setdefault(k, row.time_s)
    first_seen: dict[int, float] = {}
    for e in events:
        if e.get("event") != "early_warning":
            continue
        for s in e["sensors"]:
            p = SPoint(*s["likely"])
            for k, shape in enumerate(shapes):
                if shape.distance(p) <= 0.2:
                    first_seen.setdefault(k, float(e["t"]))
    met = set(first_contact) | set(first_seen)
    seen_first = sum(1 for k in met if k in first_seen and first_seen[k] <= first_contact.get(k, math.inf))
    xy = np.array([[r.x_m, r.y_m] for r in trace])
    v = np.array([max(r.speed_mps, 0.0) for r in trace])
    robot = mission.robot
    clearance = Workspace.from_mission(mission).clearance(xy)
    brake = float(np.max(braking_distance(v, robot.decel_mps2, robot.reaction_time_s) - clearance))
    truth = sim.truth
    reached = (
        result.exit_code == 0 and math.hypot(truth.x_m - mission.goal.x_m, truth.y_m - mission.goal.y_m) < 0.1
    )
    replans = sum(1 for e in events if e.get("event") == "replan")
    return Outcome(
        name,
        model,
        len(boxes),
        reached,
        len(met),
        seen_first,
        speeds,
        replans,
        result.travel_time_s,
        informed_plan_s,
        informed_run_s,
        brake,
        result.reason,
    )


def scenarios(rooms: int, seed: int, quick: bool) -> list[tuple[str, Mission]]:
    from tools.bench_plan import random_mission

    out = []
    for path in sorted((ROOT / "missions").glob("*.yaml")):
        if quick and path.stem == "city_blocks":
            continue
        out.append((path.stem, load_mission(path)))
    for k in range(rooms):
        out.append((f"room-{seed + k}", random_mission(16, seed=seed + k)))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rooms", type=int, default=6, help="random rooms (default 6)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--models", default="create1,create2")
    parser.add_argument("--quick", action="store_true", help="no city blocks, one box count per scenario")
    parser.add_argument("--verbose", action="store_true", help="print each run's boxes")
    parser.add_argument("--only", default="", help="only the scenarios whose name contains this")
    parser.add_argument("--no-informed-run", action="store_true", help="compare with the informed plan only")
    parser.add_argument("--breakdown", action="store_true", help="where each run's extra time went")
    args = parser.parse_args(argv)
    parts: list[tuple[str, bool, Breakdown, float]] = []
    outcomes: list[Outcome] = []
    for index, (name, base) in enumerate(scenarios(args.rooms, args.seed, args.quick)):
        if args.only and args.only not in name:
            continue
        counts = [int(np.random.default_rng((args.seed, index)).integers(1, 4))] if args.quick else [1, 2, 3]
        for model in args.models.split(","):
            mission = replace(base, robot=replace(base.robot, model=model))  # type: ignore[arg-type]
            try:
                plan = planned(mission)
            except CreateVcError as error:
                print(f"{name}: not planned ({error})", flush=True)
                continue
            for count in counts:
                # Each run's own generator: --only and --models pick runs out of the full table unchanged.
                rng = np.random.default_rng((args.seed, index, MODELS.index(model), count))
                boxes = place_boxes(mission, plan, count, rng)
                if boxes is None:
                    continue
                world = World(mission.world.boundary, (*mission.world.obstacles, *map(box_polygon, boxes)))
                informed_mission = replace(mission, world=world)
                try:
                    informed = planned(informed_mission)
                except CreateVcError:
                    print(
                        f"{name} {model} {count} boxes: blocked for the informed plan too, skipped",
                        flush=True,
                    )
                    continue
                informed_run = None
                if not args.no_informed_run:
                    r, _, _, _ = drive(informed_mission, informed, model, [], False, args.seed)
                    informed_run = r.travel_time_s if r.exit_code == 0 else None
                result, sim, log, cpu = drive(mission, plan, model, boxes, True, args.seed)
                o = judge(
                    name, mission, model, boxes, result, sim, log.events, informed.travel_time_s, informed_run
                )
                if args.breakdown:
                    parts.append(
                        (model, o.reached, breakdown(log, informed.travel_time_s), o.informed_plan_s)
                    )
                outcomes.append(o)
                ratio = o.time_s / o.informed_plan_s
                vmax = max(o.contact_speeds, default=0.0)
                print(
                    f"{name:<18} {model} {count} box  {'goal' if o.reached else 'STOP'}  "
                    f"seen {o.seen_first}/{o.met}  contacts {len(o.contact_speeds)} (max {vmax:.3f} m/s)  "
                    f"replans {o.replans}  time {o.time_s:6.1f} s / informed plan {o.informed_plan_s:6.1f} s "
                    f"= {ratio:.2f}  brake {o.brake_m * 1000:+.1f} mm  cpu {cpu:.1f} s"
                    + ("" if o.reached else f"  ({o.reason})")
                    + (f"\n    boxes {[tuple(round(v, 3) for v in b) for b in boxes]}" * args.verbose)
                    + (f"\n    {_describe(parts[-1][2])}" if args.breakdown else ""),
                    flush=True,
                )
    print()
    print(
        "model    runs  goal     seen first  contacts  max v_c   replans (mean/max)  "
        "time/informed plan (median/max)  time/informed run  brake (worst)"
    )
    for model in args.models.split(","):
        rows = [o for o in outcomes if o.model == model]
        if not rows:
            continue
        goal = sum(o.reached for o in rows) / len(rows)
        met = sum(o.met for o in rows)
        seen = sum(o.seen_first for o in rows)
        speeds = [v for o in rows for v in o.contact_speeds]
        ratios = [o.time_s / o.informed_plan_s for o in rows if o.reached]
        run_ratios = [o.time_s / o.informed_run_s for o in rows if o.reached and o.informed_run_s]
        nan = float("nan")
        ratio_median = statistics.median(ratios) if ratios else nan
        run_median = statistics.median(run_ratios) if run_ratios else nan
        print(
            f"{model}  {len(rows):4d}  {goal:6.1%}   {seen}/{met} = {seen / max(met, 1):5.1%}  "
            f"{len(speeds):5d}"
            f"     {max(speeds, default=0.0):.3f}     {statistics.mean(o.replans for o in rows):.2f}/"
            f"{max(o.replans for o in rows)}             {ratio_median:.2f}/{max(ratios, default=nan):.2f}"
            f"                        {run_median:.2f}              "
            f"{max(o.brake_m for o in rows) * 1000:+.1f} mm"
        )
    if parts:
        print()
        print("time beyond the informed plan, median share of its time over the runs that reached the goal:")
        for model in args.models.split(","):
            split_rows = [(split, plan_s) for m, ok, split, plan_s in parts if m == model and ok]
            if split_rows:
                shares = {
                    name: statistics.median([getattr(split, name) / plan_s for split, plan_s in split_rows])
                    for name in ("tracking_s", "recovery_s", "route_s", "start_turns_s")
                }
                print(f"{model}  " + "  ".join(f"{n[:-2]} {v:.2f}" for n, v in shares.items()))
    return 0


def _describe(b: Breakdown) -> str:
    return (
        f"beyond the informed plan: tracking {b.tracking_s:+.1f} s, recovery {b.recovery_s:.1f} s "
        f"(back-off {b.back_off_m:.2f} m), route {b.route_s:+.1f} s "
        f"(new legs' start turns {b.start_turns_s:.1f} s)"
    )


if __name__ == "__main__":
    raise SystemExit(main())
