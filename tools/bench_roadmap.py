"""Benchmark of the planner's geometry half: Workspace queries, roadmap (GVD), G^v and route search.

Run: .venv/bin/python tools/bench_roadmap.py  — prints the median of several runs for each stage.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from create_vc.mission import Robot, World, load_mission
from create_vc.planner.roadmap import build_roadmap
from create_vc.planner.vcgraph import build_vcgraph, candidate_routes, connect_endpoints, search_paper
from create_vc.planner.workspace import Workspace

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


def median_ms(fn: Callable[[], object], repeat: int = 7) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * statistics.median(times)


def grid_world(n: int) -> tuple[World, Robot]:
    size = 2.0 * n + 1.0
    boxes = tuple(((1 + 2 * i, 1 + 2 * j), (2 + 2 * i, 1 + 2 * j), (2 + 2 * i, 1.8 + 2 * j),
                   (1 + 2 * i, 1.8 + 2 * j))
                  for i in range(n) for j in range(n))
    return World(((0, 0), (size, 0), (size, size), (0, size)), boxes), Robot()


def main() -> None:
    print(f"{'world':24s} {'segs':>5s} {'edges':>5s} {'roadmap':>9s} {'connect+G^v':>12s} {'paper':>8s} "
          f"{'k=20':>8s} {'clear 5k':>9s}")
    cases = [(p.stem, load_mission(p)) for p in sorted(MISSIONS.glob("*.yaml"))]
    for name, mission in cases:
        ws = Workspace.from_mission(mission)
        report(name, ws, mission.start, mission.goal)
    from create_vc.mission import Pose

    for n in (5, 10, 20):
        world, robot = grid_world(n)
        ws = Workspace(world, robot)
        size = 2.0 * n + 1.0
        report(f"grid {n}x{n} boxes", ws, Pose(0.5, 0.5), Pose(size - 0.5, size - 0.5))


def report(name: str, ws: Workspace, start, goal) -> None:
    rm = build_roadmap(ws)
    t_roadmap = median_ms(lambda: build_roadmap(ws))
    con = connect_endpoints(rm, ws, start, goal)
    t_graph = median_ms(lambda: build_vcgraph(connect_endpoints(rm, ws, start, goal), ws))
    vc = build_vcgraph(con, ws)
    t_paper = median_ms(lambda: search_paper(vc))
    t_k = median_ms(lambda: candidate_routes(vc, 20), repeat=3)
    minx, miny, maxx, maxy = ws.bounds
    pts = np.random.default_rng(1).uniform([minx, miny], [maxx, maxy], (5000, 2))
    t_clear = median_ms(lambda: ws.clearance(pts))
    print(f"{name:24s} {len(ws.wall_segments):5d} {len(rm.edges):5d} {t_roadmap:7.1f}ms {t_graph:10.1f}ms "
          f"{t_paper:6.1f}ms {t_k:6.1f}ms {t_clear:7.1f}ms")


if __name__ == "__main__":
    main()
