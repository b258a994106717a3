"""Benchmark: planning time against obstacle vertex count (100 … 10,000), and its growth exponent.

Worlds: random non-overlapping convex polygons (3–8 vertices, radius 0.15–0.3 m) on a jittered 1.2 m
grid in a square room, start bottom-left, goal top-right; the gaps between polygons (≥ 0.5 m) are
always wider than the robot (0.34 m). Planning time is measured in-process with the imports done and
one warm-up run, as the best of ``--repeat`` runs of ``plan_mission`` (exact cost). The exponent is the
least-squares slope of log(time) against log(vertices).

Goals (issue 5, part 9): < 50 ms for missions/paper_experiment.yaml, < 2 s at 10,000 vertices,
exponent ≤ 1.2.

    .venv/bin/python tools/bench_plan.py [--sizes 100 300 1000 3000 10000] [--repeat 3] [--profile N]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from create_vc.mission import Mission, Pose, Robot, World, load_mission
from create_vc.planner import plan_mission

ROBOT = Robot(
    model="create2", radius_m=0.17, max_speed_mps=0.5, accel_mps2=0.1, decel_mps2=0.1, min_turn_radius_m=0.3
)
CELL_M = 1.2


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
        # Evenly spread angles, jittered by at most a quarter spacing: convex, no sliver edges.
        spacing = 2 * math.pi / n
        angles = rng.uniform(0, 2 * math.pi) + spacing * (np.arange(n) + rng.uniform(-0.25, 0.25, n))
        obstacles.append(
            tuple((round(cx + r * math.cos(a), 4), round(cy + r * math.sin(a), 4)) for a in angles)
        )
    boundary = ((0.0, 0.0), (size, 0.0), (size, size), (0.0, size))
    return Mission(
        robot=ROBOT,
        world=World(boundary, tuple(obstacles)),
        start=Pose(0.4, 0.4),
        goal=Pose(size - 0.4, size - 0.4),
        name=f"random-{n_vertices}",
        source=f"<random {n_vertices} vertices, seed {seed}>",
    )


#: Best CPU time (process_time) of the last ``time_plan`` call: less sensitive than wall time to other
#: processes sharing the cores (this machine has two, often shared).
LAST_CPU_S = math.nan


def time_plan(mission: Mission, repeat: int) -> tuple[float, object]:
    """Best wall time of ``repeat`` runs after a warm-up, and the plan of that run (CPU: LAST_CPU_S)."""
    global LAST_CPU_S
    plan_mission(mission)  # warm-up
    best, plan, cpu = math.inf, None, math.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        result = plan_mission(mission)
        elapsed = time.perf_counter() - t0
        cpu = min(cpu, time.process_time() - c0)
        if elapsed < best:
            best, plan = elapsed, result
    LAST_CPU_S = cpu
    return best, plan


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 300, 1000, 3000, 10000])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--profile", type=int, default=0, help="cProfile one plan of this many vertices")
    args = parser.parse_args(argv)

    if args.profile:
        import cProfile
        import pstats

        mission = random_mission(args.profile, args.seed)
        plan_mission(mission)
        prof = cProfile.Profile()
        prof.enable()
        plan_mission(mission)
        prof.disable()
        pstats.Stats(prof).sort_stats("cumulative").print_stats(35)
        return 0

    paper = Path(__file__).resolve().parent.parent / "missions" / "paper_experiment.yaml"
    if paper.exists():
        t, plan = time_plan(load_mission(paper), max(args.repeat, 5))
        tr = plan.trajectory  # type: ignore[attr-defined]
        print(
            f"paper_experiment.yaml: {t * 1e3:.1f} ms (goal < 50 ms: {t / 0.05:.2f} of it; CPU "
            f"{LAST_CPU_S * 1e3:.1f} ms), travel {tr.travel_time_s:.2f} s"
        )
    else:
        print(f"{paper} not found: skipping the paper-experiment timing")

    header = ("vertices", "obstacles", "room m", "plan ms", "cpu ms", "travel s", "length m")
    print(" ".join(f"{h:>9}" for h in header) + "  routes")
    xs, ys, own, cpus = [], [], [], []
    for n in args.sizes:
        mission = random_mission(n, args.seed)
        t, plan = time_plan(mission, args.repeat)
        tr = plan.trajectory  # type: ignore[attr-defined]
        nv = sum(len(o) for o in mission.world.obstacles)
        size = mission.world.boundary[1][0]
        print(
            f"{nv:9d} {len(mission.world.obstacles):9d} {size:9.1f} {t * 1e3:9.1f} {LAST_CPU_S * 1e3:9.1f} "
            f"{tr.travel_time_s:9.2f} "
            f"{tr.length_m:9.2f} {plan.routes_realized:>3}/{plan.routes_considered:<3}"  # type: ignore[attr-defined]
            + "  (routes {routes:.0f} [roadmap {roadmap:.0f}] / trajectory {trajectory:.0f} / certify "
            "{certify:.0f} ms)".format(
                **{k: 1e3 * v for k, v in plan.timings_s.items()}  # type: ignore[attr-defined]
            )
        )
        xs.append(nv)
        ys.append(t)
        cpus.append(LAST_CPU_S)
        own.append(plan.timings_s["trajectory"] + plan.timings_s["certify"])  # type: ignore[attr-defined]
    if len(xs) >= 2:
        slope = float(np.polyfit(np.log(xs), np.log(ys), 1)[0])
        print(f"growth exponent (log-log least squares): {slope:.3f} (goal <= 1.2)")
        own_slope = float(np.polyfit(np.log(xs), np.log(own), 1)[0])
        print(
            f"  of which trajectory + certification: exponent {own_slope:.3f}, "
            f"{own[-1] * 1e3:.0f} ms at the largest"
        )
        print(f"time at {xs[-1]} vertices: {ys[-1]:.3f} s (goal < 2 s at 10,000: {ys[-1] / 2.0:.2f} of it; "
              f"CPU {cpus[-1]:.3f} s, exponent {float(np.polyfit(np.log(xs), np.log(cpus), 1)[0]):.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
