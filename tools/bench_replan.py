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
        [--only NAME] [--verbose] [--breakdown] [--oracle] [--sequential] [--no-informed-run]

``--breakdown`` adds where each run's time beyond the informed plan went (Breakdown) and the median
shares; ``--oracle`` adds each run's lower bound for a stop-and-re-plan robot (``oracle``; its docstring
says why it is one) and the median oracle/informed plan per model; ``--sequential`` adds the same
estimate for a robot that learns the boxes one at a time, as a stop-and-re-plan robot does
(``sequential_oracle``: one stop, restart and start turn per box met; about twice the run time);
``--only`` and ``--models`` run a subset of the same runs (each run's boxes come from their own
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
from create_vc.executive.replan import ReplanConfig, Replanner, start_heading_rad  # noqa: E402
from create_vc.executive.telemetry import RunLog  # noqa: E402
from create_vc.mission import Mission, Pose, World, load_mission, mission_to_dict  # noqa: E402
from create_vc.plan_file import PlanFile, plan_file_of  # noqa: E402
from create_vc.planner import plan_mission  # noqa: E402
from create_vc.planner.workspace import Workspace  # noqa: E402
from create_vc.sim.proximity import ProximityModel  # noqa: E402
from create_vc.sim.world import Room, box_polygon  # noqa: E402
from firmware_protocol import Model  # noqa: E402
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
    oracle: Oracle | None = None
    sequential: Oracle | None = None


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


@dataclass(frozen=True)
class Oracle:
    """A run's lower bound (see ``oracle``): its time (s, inf if no stop point plans), where it stops
    (progress along the first plan, m), the free back-off it plans from (m), and where the path first
    comes within sensor reach of a box and first touches one (m)."""

    time_s: float
    stop_s_m: float
    back_off_m: float
    sense_s_m: float
    contact_s_m: float


#: The oracle's free back-offs (m): none, the bump's back-off, up to the longest the Replanner makes.
ORACLE_BACK_OFFS_M = (0.0, 0.10, 0.25, 0.40)


def sensing_span(
    ref: ReferencePath, model: str, radius_m: float, boxes: list[Box], step_m: float = 0.01
) -> tuple[float, float] | None:
    """(s_sense, s_contact) along ``ref``: the first progress where a proximity sensor of the simulator's
    model (sim/proximity.py: its rays, cones and reach, at the sensors' places in
    firmware_protocol/proximity.py) would return any hit on a box, or the disc touches one (the bumper,
    which is all a Create 1 has ahead: its wall sensor looks right), and the first progress where the
    disc touches a box. None if the path never comes within reach of a box."""
    room = Room(None, map(box_polygon, boxes))
    sensors = ProximityModel(Model(model), room, radius_m)
    sense = None
    n = max(2, int(math.ceil(ref.length_m / step_m)) + 1)
    for i in range(n):
        s = ref.length_m * i / (n - 1)
        x, y, heading, _ = ref.at(s)
        touching = room.nearest(x, y)[0] <= radius_m
        if sense is None and (touching or any(math.isfinite(r) for r in sensors.ranges(x, y, heading))):
            sense = s
        if touching:
            return (s if sense is None else sense), s
    return None if sense is None else (sense, ref.length_m)


def oracle(
    mission: Mission, plan: PlanFile, informed_mission: Mission, boxes: list[Box], stops: int = 4
) -> Oracle:
    """A lower bound on the travel time of a robot that stops and re-plans (issue 18's design: stop, back
    off, re-plan from the pose and heading, at rest, with the same planner) on this run.

    The robot drives ``plan`` (the plan that knew no box) until it first *could* sense a box: the first
    progress s_sense where any box comes within the simulator's sensor reach (sensing_span: the light
    bumps' 0.30 m, the Create 1 wall sensor's 0.15 m to its right, else the bumper's contact). Then, for
    stop points s between s_sense and the first contact s_contact (``stops`` of them, evenly spaced) and
    each free back-off b in ORACLE_BACK_OFFS_M, it costs plan_time(s), the first plan's own time to s,
    plus the time of the plan from the pose backed b straight off the path's pose at s, at rest, with
    that heading, on the map holding ALL the boxes exactly, planned by the Replanner's own planner call
    and safety model (its margin m carried on from the s + b driven); the oracle is the least of these.

    Why it is (approximately) a lower bound on what the real run can do:

    - the real robot cannot reach s sooner than the plan (it flies the plan's maximal profile at best),
      and it cannot stop for a box before it senses one (the sensors' full reach is used, beyond the
      early warning's threshold), nor later than its first contact;
    - here recovery is free: no braking from the plan's speed at s, no spin-down, no back-off time, no
      confirmed stops, no crawl under the warning cap, no turn spent outside the plan;
    - it knows every box at once and exactly: no second stop, no repeated sightings of one box;
    - the margin m is carried on from s + b only, while a real run has driven at least that far.

    Approximately, because: a real run plans around the shapes it added, which stand for what it saw
    and may leave out part of the box (that is why a detour can meet a box again), so one leg can be
    planned closer to the box, and faster, than the oracle's round the whole box (measured: city_blocks,
    Create 2, 1 box, a run of 76.1 s against a bound of 77.4 s, the one run of 60 below its bound); the
    planner is not globally optimal (a larger map or margin can by chance give a faster plan, and so can
    a real start a little off the path); the stop points and back-offs are sampled, not a continuum;
    and a run whose robot passes a box without stopping (one only grazing the route) is bounded too
    high, since the oracle stops anyway.
    """
    ref = ReferencePath.from_plan(plan)
    radius = mission.robot.radius_m
    span = sensing_span(ref, mission.robot.model, radius, boxes)
    if span is None:
        return Oracle(ref.travel_time_s, ref.length_m, 0.0, ref.length_m, ref.length_m)
    s_sense, s_contact = span
    best = best_stop(ref, Replanner(informed_mission, plan), s_sense, s_contact, stops, ORACLE_BACK_OFFS_M)
    if best is None:
        return Oracle(math.inf, s_sense, 0.0, s_sense, s_contact)
    total, s, back, _ = best
    return Oracle(total, s, back, s_sense, s_contact)


def best_stop(
    ref: ReferencePath,
    planner: Replanner,
    s_sense: float,
    s_contact: float,
    stops: int,
    back_offs: tuple[float, ...],
    driven_m: float = 0.0,
) -> tuple[float, float, float, Any] | None:
    """The oracles' choice of where to stop on ``ref`` and how far to back off: of ``stops`` points
    evenly from s_sense to s_contact and each back-off b, the one whose plan at rest from the pose backed
    b straight off the path's pose there (with that heading, by ``planner``'s own planner call, its
    margin carried on from ``driven_m`` + s + b) ends soonest: (ref's time to s + that plan's time, s, b,
    the leg), or None if no stop point plans."""
    best: tuple[float, float, float, Any] | None = None
    for k in range(stops):
        s = s_sense + (s_contact - s_sense) * k / max(stops - 1, 1)
        x, y, heading, _ = ref.at(s)
        for back in back_offs:
            planner.backed_m = driven_m + s + back  # the margin m carried on (Replanner.safety)
            start = Pose(
                x - back * math.cos(heading), y - back * math.sin(heading), start_heading_rad(heading)
            )
            try:
                leg = planner._plan(planner.known_mission(start))
            except CreateVcError:
                continue
            total = ref.plan_time_at(s) + leg.ref.travel_time_s
            if best is None or total < best[0]:
                best = (total, s, back, leg)
    return best


def sequential_oracle(
    mission: Mission,
    plan: PlanFile,
    boxes: list[Box],
    stops: int = 2,
    back_offs: tuple[float, ...] = ORACLE_BACK_OFFS_M,
) -> Oracle:
    """A tighter estimate than ``oracle`` of the best a stop-and-re-plan robot can do: it learns the boxes
    one at a time, as the issue's design does (a robot cannot map a box before its sensors reach it).

    Leg by leg: the robot drives the leg's plan until the first box not yet known comes within the
    simulator's sensor reach (sensing_span, as in ``oracle``); it stops there or later, up to the first
    contact with any box not yet known (``stops`` points, evenly spaced; as ``oracle`` bounds its stops
    by the first contact with any box), backs off b in ``back_offs`` for free, learns that
    box (and any other its sensors reach at the same point) *exactly*, and re-plans at rest from the
    backed pose with the path's heading on the known map plus the boxes learned, under the Replanner's
    own planner call and safety model, with the margin m carried on from all the distance driven; of the
    stop points and back-offs it keeps the one whose new leg ends soonest (greedy: one choice per stop,
    not a search over the whole sequence). The time counts each leg's own plan time to its stop point
    plus the last leg's plan time; stopping, waiting and backing off are free, as in ``oracle``.

    Like ``oracle`` it is an estimate from below, not a proof: it maps each box exactly at first
    sight (a real run maps less, or more, than the box), and the greedy choice and the sampled stop
    points can miss a better sequence. Against ``oracle`` it adds what knowing every box at the first
    stop hides: one stop, restart and start turn per box the route meets, and the route to the
    next box planned without knowing it.

    Its Oracle's fields, unlike ``oracle``'s: stop_s_m is the last stop's progress along its own leg,
    back_off_m the sum of the back-offs, sense_s_m and contact_s_m the first leg's; a stop with no
    plan from any of its points gives (inf, that leg's s_sense, 0, the first leg's span)."""
    ref = ReferencePath.from_plan(plan)
    radius = mission.robot.radius_m
    known: list[Box] = []
    elapsed = 0.0
    driven = 0.0
    first: tuple[float, float] | None = None
    backs = 0.0
    last_stop = ref.length_m
    for _ in range(len(boxes) + 1):
        unknown = [b for b in boxes if b not in known]
        spans = [(sensing_span(ref, mission.robot.model, radius, [b], 0.01), b) for b in unknown]
        met = [(span, b) for span, b in spans if span is not None and span[0] < ref.length_m - 1e-6]
        if not met:
            return Oracle(
                elapsed + ref.travel_time_s, last_stop, backs, *(first or (ref.length_m, ref.length_m))
            )
        s_sense = min(span[0] for span, _ in met)
        # Not the first-sensed box's own contact: the robot must stop at the first contact with any box
        # (one sensed later may stand nearer the route), and a box never touched "contacts" at the end.
        s_contact = min(span[1] for span, _ in met)
        if first is None:
            first = (s_sense, s_contact)
        learned = [b for span, b in met if span[0] <= s_sense + 1e-9]
        world = World(mission.world.boundary, (*mission.world.obstacles, *map(box_polygon, known + learned)))
        planner = Replanner(replace(mission, world=world), plan)
        best = best_stop(ref, planner, s_sense, s_contact, stops, back_offs, driven)
        if best is None:
            return Oracle(math.inf, s_sense, 0.0, *first)
        _, s, back, leg = best
        elapsed += ref.plan_time_at(s)
        driven += s + back
        backs += back
        last_stop = s
        known += learned
        ref = leg.ref
    # Not reached: each leg learns at least one box, so the leg after the last box returns above.
    return Oracle(elapsed + ref.travel_time_s, last_stop, backs, *(first or (0.0, 0.0)))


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
    parser.add_argument("--oracle", action="store_true", help="each run's stop-and-re-plan lower bound")
    parser.add_argument(
        "--sequential", action="store_true", help="each run's bound learning one box per stop (slower)"
    )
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
                if args.oracle:
                    o.oracle = oracle(mission, plan, informed_mission, boxes)
                if args.sequential:
                    o.sequential = sequential_oracle(mission, plan, boxes)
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
                    + (f"  oracle {_oracle_text(o)}" if o.oracle is not None else "")
                    + (f"  sequential {_bound_text(o.sequential, o)}" if o.sequential is not None else "")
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
    if args.oracle:
        _print_bounds(
            outcomes,
            args.models,
            "oracle",
            "oracle (stop-and-re-plan lower bound, see oracle()) over the informed plan, all runs:",
            "runs planned from a stop",
        )
    if args.sequential:
        _print_bounds(
            outcomes,
            args.models,
            "sequential",
            "sequential oracle (one box learned per stop, see sequential_oracle()) over the informed plan:",
            "runs reach the goal",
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


def _print_bounds(outcomes: list[Outcome], models: str, field: str, title: str, finite_label: str) -> None:
    """Per model, the median, least and largest of an Outcome's bound (``field``: oracle or sequential)
    over the informed plan, over the runs whose bound is finite."""
    print()
    print(title)
    for model in models.split(","):
        bounds = [
            getattr(o, field).time_s / o.informed_plan_s
            for o in outcomes
            if o.model == model and getattr(o, field)
        ]
        finite = [b for b in bounds if math.isfinite(b)]
        if finite:
            print(
                f"{model}  median {statistics.median(finite):.2f}  min {min(finite):.2f}  "
                f"max {max(finite):.2f}  ({len(finite)} of {len(bounds)} {finite_label})"
            )


def _oracle_text(o: Outcome) -> str:
    b = o.oracle
    assert b is not None
    return (
        f"{b.time_s:6.1f} s = {b.time_s / o.informed_plan_s:.2f} (sense s={b.sense_s_m:.2f} m, "
        f"contact {b.contact_s_m:.2f} m, stop {b.stop_s_m:.2f} m, back {b.back_off_m:.2f} m)"
    )


def _bound_text(b: Oracle, o: Outcome) -> str:
    return f"{b.time_s:6.1f} s = {b.time_s / o.informed_plan_s:.2f} (back {b.back_off_m:.2f} m)"


def _describe(b: Breakdown) -> str:
    return (
        f"beyond the informed plan: tracking {b.tracking_s:+.1f} s, recovery {b.recovery_s:.1f} s "
        f"(back-off {b.back_off_m:.2f} m), route {b.route_s:+.1f} s "
        f"(new legs' start turns {b.start_turns_s:.1f} s)"
    )


if __name__ == "__main__":
    raise SystemExit(main())
