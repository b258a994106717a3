"""Benchmark: planning time against obstacle vertex count (100 … 10,000), as a ratio to the Voronoi floor.

Two kinds of world, each at every size:
- ``room``: random non-overlapping convex polygons (3–8 vertices, radius 0.15–0.3 m) on a jittered 1.2 m
  grid in a square room, start bottom-left, goal top-right; every gap (≥ 0.5 m) is wider than the
  robot (0.34 m).
- ``hall``: a long hall (8 m × 58 m at 10,000 vertices) split into ten 0.8 m lanes by nine fences of
  small quadrilaterals 0.2 m apart (too narrow to pass), each fence with two 1 m doors at random
  places; start in the first lane at the left end, goal in the last lane at the right end, so the
  route weaves through the doors (129 m at the top size). Smaller halls have fewer fences (one at
  100 vertices), about the same length-to-width ratio.

The floor is what the exact Voronoi diagram itself costs, measured in the same process on the same
world: shapely's union of the obstacles and the free space's rings, pyvoronoi's construction from
those segments, and reading its edges, vertices and cells into Python (``voronoi_floor``). Planning
time is the best of ``--repeat`` runs of ``plan_mission`` (wall and CPU time, after one warm-up);
the exponent is the least-squares slope of log(time) against log(vertices). ``--cli`` also times
``create-vc plan MISSION --out PLAN.json --robot ROBOT.yaml`` end to end as a subprocess on the
largest worlds, with Python's bytecode cache as an installed create-vc has it (pip byte-compiles at
install; the cache goes to a temporary folder, filled by one untimed run), and where
PYTHONDONTWRITEBYTECODE is set also as that environment runs it, compiling every module at each start.

The random worlds are planned under the robot's safety model with a localization margin of zero
(``BENCH_PROFILE``: a calibrated robot with perfect localization, passed to the command line as
``--robot``): under the uncalibrated default margin m(s) = 1 cm + 1 % of s, routes of 70 m or more
through 0.5 m gaps have no room at all (issue 13), and the benchmark times planning, not refusals.
paper_experiment.yaml is planned as ``create-vc plan`` plans it (the default model).

Goals (issue 17): plan ≤ 2× the floor at 10,000 vertices on both kinds of world, ``create-vc plan``
end to end ≤ 2.5× the floor, paper_experiment ≤ 50 ms, growth exponent ≤ 1.1.

    .venv/bin/python tools/bench_plan.py [--sizes 100 300 1000 3000 10000] [--kinds room hall]
        [--repeat 3] [--cli] [--profile N --kinds hall] [--cost exact|paper|speedgraph]
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from create_vc.mission import Mission, Pose, Robot, World, load_mission, mission_to_dict
from create_vc.planner import plan_mission
from create_vc.robot_profile import RobotProfile, profile_to_dict, safety_model
from create_vc.safety import SafetyModel

ROBOT = Robot(
    model="create2", radius_m=0.17, max_speed_mps=0.5, accel_mps2=0.1, decel_mps2=0.1, min_turn_radius_m=0.3
)
CELL_M = 1.2
ROOT = Path(__file__).resolve().parent.parent
#: A calibrated Create 2 with nominal wheels and perfect localization (zero margin): see the docstring.
BENCH_PROFILE = RobotProfile(model="create2", date="2026-12-17T00:00:00Z", wheel_scale_left=1.0,
                             wheel_scale_right=1.0, wheel_base_m=0.235, margin_base_m=0.0,
                             margin_per_m=0.0)


def bench_safety(mission: Mission) -> SafetyModel:
    """The model the random worlds are planned under: the robot's, with BENCH_PROFILE's zero margin."""
    return safety_model(mission.robot, BENCH_PROFILE)

# The hall: lanes, fences of quadrilaterals, doors.
HALL_LANES = 10
LANE_M = 0.8
QUAD_SPACING_M = 0.2
DOOR_M = 1.0
DOORS_PER_FENCE = 2


def random_mission(n_vertices: int, seed: int = 0) -> Mission:
    """A square room holding random convex polygons with about ``n_vertices`` vertices in total."""
    rng = np.random.default_rng(seed)
    sides: list[int] = []
    while sum(sides) < n_vertices:
        sides.append(int(rng.integers(3, 9)))
    side_cells = math.ceil(math.sqrt(len(sides)))
    size = side_cells * CELL_M + CELL_M  # a free margin of half a cell all round
    cells = [(i, j) for i in range(side_cells) for j in range(side_cells)]
    chosen = rng.permutation(len(cells))[: len(sides)]
    obstacles = []
    for k, n in zip(chosen, sides, strict=True):
        i, j = cells[int(k)]
        cx = CELL_M * (i + 1) + rng.uniform(-0.05, 0.05)
        cy = CELL_M * (j + 1) + rng.uniform(-0.05, 0.05)
        r = rng.uniform(0.15, 0.3)
        obstacles.append(_convex(rng, cx, cy, r, n))
    boundary = ((0.0, 0.0), (size, 0.0), (size, size), (0.0, size))
    return Mission(
        robot=ROBOT,
        world=World(boundary, tuple(obstacles)),
        start=Pose(0.4, 0.4),
        goal=Pose(size - 0.4, size - 0.4),
        name=f"random-{n_vertices}",
        source=f"<random {n_vertices} vertices, seed {seed}>",
    )


def _convex(rng: np.random.Generator, cx: float, cy: float, r: float, n: int
            ) -> tuple[tuple[float, float], ...]:
    """A convex n-gon around (cx, cy): evenly spread angles jittered by at most a quarter spacing."""
    spacing = 2 * math.pi / n
    angles = rng.uniform(0, 2 * math.pi) + spacing * (np.arange(n) + rng.uniform(-0.25, 0.25, n))
    # float(round(...)): the same rounding as before (numpy's for numpy centres), plain floats for YAML.
    return tuple((float(round(cx + r * math.cos(a), 4)), float(round(cy + r * math.sin(a), 4)))
                 for a in angles)


def hall_mission(n_vertices: int, seed: int = 0) -> Mission:
    """A long hall of lanes split by fences of small quadrilaterals (``n_vertices`` or a few more)."""
    rng = np.random.default_rng(seed)
    # Nine fences at 2,500 quadrilaterals, fewer in smaller halls (about the same length/width ratio).
    fences = min(HALL_LANES - 1, max(1, round(math.sqrt(n_vertices / 4 / 30))))
    per_fence = math.ceil(n_vertices / 4 / fences)  # full fences: a short one would leave a gap
    # Each door takes the place of DOOR_M / spacing quads; the hall is as long as the fence needs.
    door_slots = round(DOOR_M / QUAD_SPACING_M)
    slots = per_fence + DOORS_PER_FENCE * door_slots
    length = slots * QUAD_SPACING_M  # fences run from wall to wall
    obstacles = []
    for f in range(fences):
        y = LANE_M * (f + 1)
        taken = np.zeros(slots, dtype=bool)
        for _ in range(DOORS_PER_FENCE):
            while True:
                at = int(rng.integers(0, slots - door_slots))
                if not taken[max(0, at - 2) : at + door_slots + 2].any():
                    taken[at : at + door_slots] = True
                    break
        for s in np.flatnonzero(~taken):
            cx = QUAD_SPACING_M * (s + 0.5) + rng.uniform(-0.01, 0.01)
            obstacles.append(_convex(rng, cx, y + rng.uniform(-0.01, 0.01), rng.uniform(0.05, 0.08), 4))
    height = LANE_M * (fences + 1)
    boundary = ((0.0, 0.0), (length, 0.0), (length, height), (0.0, height))
    return Mission(
        robot=ROBOT,
        world=World(boundary, tuple(obstacles)),
        start=Pose(0.4, LANE_M / 2),
        goal=Pose(length - 0.4, height - LANE_M / 2),
        name=f"hall-{n_vertices}",
        source=f"<hall {n_vertices} vertices, seed {seed}>",
    )


WORLDS: dict[str, Callable[[int, int], Mission]] = {"room": random_mission, "hall": hall_mission}


def voronoi_floor(mission: Mission) -> tuple[float, float]:
    """(wall s, CPU s) of the exact Voronoi diagram alone: union, free-space rings, pyvoronoi, read out."""
    import pyvoronoi
    import shapely

    t0, c0 = time.perf_counter(), time.process_time()
    boundary = shapely.Polygon(mission.world.boundary)
    merged = shapely.unary_union([shapely.Polygon(o) for o in mission.world.obstacles])
    free = shapely.difference(boundary, merged)
    coords, part = shapely.get_coordinates(shapely.get_rings(free), return_index=True)
    minx, miny, maxx, maxy = boundary.bounds
    origin = np.array([round((minx + maxx) / 2), round((miny + maxy) / 2)])
    coords = coords - origin
    same = part[:-1] == part[1:]
    a, b = coords[:-1][same], coords[1:][same]
    pv = pyvoronoi.Pyvoronoi(10_000)
    for s in np.stack((a, b), axis=1).tolist():
        pv.AddSegment(s)
    pv.Construct()
    pv.GetVertices()
    pv.GetEdges()
    pv.GetCells()
    return time.perf_counter() - t0, time.process_time() - c0


def best_floor(mission: Mission, repeat: int) -> tuple[float, float]:
    """The best wall and the best CPU time of ``repeat`` floor measurements."""
    runs = [voronoi_floor(mission) for _ in range(repeat)]
    return min(r[0] for r in runs), min(r[1] for r in runs)


def best_of(fn: Callable[[], object], repeat: int) -> tuple[float, float, object]:
    """(best wall s, best CPU s, result of the best run) of ``repeat`` runs after a warm-up."""
    fn()
    best, cpu, out = math.inf, math.inf, None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        result = fn()
        elapsed = time.perf_counter() - t0
        cpu = min(cpu, time.process_time() - c0)
        if elapsed < best:
            best, out = elapsed, result
    return best, cpu, out


def time_plan(mission: Mission, repeat: int, cost: str = "exact", safety: SafetyModel | None = None
              ) -> tuple[float, float, object]:
    """Best wall and CPU time of ``plan_mission`` over ``repeat`` runs after a warm-up, and its plan."""
    return best_of(lambda: plan_mission(mission, cost, safety=safety), repeat)


def cli_environment(pycache: Path | None) -> dict[str, str]:
    """The environment ``create-vc`` runs in for the benchmark: this one, and with ``pycache`` given,
    Python's bytecode cache on (in that folder, not the source tree) even where PYTHONDONTWRITEBYTECODE
    turns it off, as for an installed create-vc (pip byte-compiles what it installs). ``None``: as is."""
    env = dict(os.environ)
    if pycache is not None:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(pycache)
    return env


def time_cli(mission: Mission, repeat: int, cached: bool = True) -> tuple[float, float]:
    """Best wall time and its child CPU time of ``create-vc plan MISSION --out PLAN.json --robot ROBOT.yaml``
    (a subprocess; the profile is BENCH_PROFILE, so it plans what ``time_plan`` does). ``cached``: with
    the bytecode cache (``cli_environment``), filled by one untimed run first."""
    import yaml

    exe = Path(sys.executable).with_name("create-vc")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "create_vc"]
    best, cpu = math.inf, math.inf
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "mission.yaml"
        path.write_text(yaml.safe_dump(mission_to_dict(mission)))
        robot = Path(tmp) / "robot.yaml"
        robot.write_text(yaml.safe_dump(profile_to_dict(BENCH_PROFILE)))
        env = cli_environment(Path(tmp) / "pycache" if cached else None)
        args = [*cmd, "plan", str(path), "--out", str(Path(tmp) / "plan.json"), "--robot", str(robot)]
        if cached:
            subprocess.run(args, check=True, stdout=subprocess.DEVNULL, env=env)
        for _ in range(repeat):
            before = os.times()
            t0 = time.perf_counter()
            subprocess.run(args, check=True, stdout=subprocess.DEVNULL, env=env)
            elapsed = time.perf_counter() - t0
            after = os.times()
            if elapsed < best:
                best = elapsed
                cpu = (after.children_user - before.children_user) + (after.children_system
                                                                       - before.children_system)
    return best, cpu


def _slope(xs: list[float], ys: list[float]) -> float:
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 300, 1000, 3000, 10000])
    parser.add_argument("--kinds", nargs="+", choices=sorted(WORLDS), default=["room", "hall"])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--cli", action="store_true", help="time `create-vc plan` on the largest worlds")
    parser.add_argument("--no-paper", action="store_true", help="skip paper_experiment.yaml")
    parser.add_argument("--profile", type=int, default=0, help="cProfile one plan of this many vertices")
    parser.add_argument("--cost", default="exact", help="route cost to time (exact, paper, speedgraph)")
    args = parser.parse_args(argv)

    if args.profile:
        import cProfile
        import pstats

        mission = WORLDS[args.kinds[0]](args.profile, args.seed)
        plan_mission(mission, args.cost, safety=bench_safety(mission))
        prof = cProfile.Profile()
        prof.enable()
        plan_mission(mission, args.cost, safety=bench_safety(mission))
        prof.disable()
        pstats.Stats(prof).sort_stats("cumulative").print_stats(45)
        return 0

    paper = ROOT / "missions" / "paper_experiment.yaml"
    if not args.no_paper and paper.exists():
        t, cpu, plan = time_plan(load_mission(paper), max(args.repeat, 5), args.cost)
        tr = plan.trajectory  # type: ignore[attr-defined]
        print(f"paper_experiment.yaml: {t * 1e3:.1f} ms wall, {cpu * 1e3:.1f} ms CPU (goal <= 50 ms: "
              f"{t / 0.05:.2f} of it), travel {tr.travel_time_s:.6f} s")

    header = ("vertices", "floor ms", "plan ms", "x floor", "floor cpu", "plan cpu", "x cpu", "travel s",
              "length m")
    for kind in args.kinds:
        print(f"\n{kind}:")
        print(" ".join(f"{h:>9}" for h in header) + "  routes  (stages ms)")
        xs: list[float] = []
        ys: list[float] = []
        cpus: list[float] = []
        ratios: list[float] = []
        cpu_ratios: list[float] = []
        largest: Mission | None = None
        for n in args.sizes:
            mission = WORLDS[kind](n, args.seed)
            floor, floor_cpu = best_floor(mission, args.repeat + 1)
            t, cpu, plan = time_plan(mission, args.repeat, args.cost, bench_safety(mission))
            tr = plan.trajectory  # type: ignore[attr-defined]
            nv = sum(len(o) for o in mission.world.obstacles)
            ms = {k: 1e3 * v for k, v in plan.timings_s.items()}  # type: ignore[attr-defined]
            print(
                f"{nv:9d} {floor * 1e3:9.1f} {t * 1e3:9.1f} {t / floor:9.2f} {floor_cpu * 1e3:9.1f} "
                f"{cpu * 1e3:9.1f} {cpu / floor_cpu:9.2f} "
                f"{tr.travel_time_s:9.3f} {tr.length_m:9.2f} "
                f"{plan.routes_realized:>3}/{plan.routes_considered:<3}"  # type: ignore[attr-defined]
                f"  (roadmap {ms['roadmap']:.0f}, routes {ms['routes'] - ms['roadmap']:.0f}, trajectory "
                f"{ms['trajectory']:.0f}, shortcut {ms['shortcut']:.0f}, certify {ms['certify']:.0f})"
            )
            xs.append(nv)
            ys.append(t)
            cpus.append(cpu)
            ratios.append(t / floor)
            cpu_ratios.append(cpu / floor_cpu)
            largest = mission
        if len(xs) >= 2:
            print(f"growth exponent: wall {_slope(xs, ys):.3f}, CPU {_slope(xs, cpus):.3f} (goal <= 1.1)")
        print(f"at {xs[-1]:.0f} vertices: plan / floor = {ratios[-1]:.2f} wall, {cpu_ratios[-1]:.2f} CPU "
              "(goal <= 2)")
        if args.cli and largest is not None:
            floor, floor_cpu = best_floor(largest, args.repeat + 1)
            wall, cpu = time_cli(largest, max(1, args.repeat - 1))
            print(f"create-vc plan --out (subprocess) at {xs[-1]:.0f} vertices: {wall:.3f} s wall, "
                  f"{cpu:.3f} s CPU; x floor {wall / floor:.2f} wall, {cpu / floor_cpu:.2f} CPU "
                  f"(floor {floor:.3f} s, {floor_cpu:.3f} s CPU; goal <= 2.5)")
            if os.environ.get("PYTHONDONTWRITEBYTECODE"):  # this run's own setting, compiling every start
                wall, cpu = time_cli(largest, max(1, args.repeat - 1), cached=False)
                print(f"  without the bytecode cache (PYTHONDONTWRITEBYTECODE is set here): {wall:.3f} s "
                      f"wall, {cpu:.3f} s CPU; x floor {wall / floor:.2f} wall, {cpu / floor_cpu:.2f} CPU")
    return 0


if __name__ == "__main__":
    sys.exit(main())
