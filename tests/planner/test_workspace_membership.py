"""Workspace.contains_xy (boundary and obstacle tests) against shapely's point-in-free-space test."""

from __future__ import annotations

import numpy as np
import shapely

from create_vc.mission import World
from create_vc.planner.workspace import Workspace
from tests.support.worlds import ROBOT, box

# Overlapping boxes, a ring of boxes enclosing a free pocket (a hole in the merged obstacle), an
# obstacle crossing the outer wall, one touching another at a corner, and a concave boundary.
BOUNDARY = ((0.0, 0.0), (8.0, 0.0), (8.0, 5.0), (4.0, 5.0), (4.0, 3.5), (0.0, 3.5))
OBSTACLES = (
    box(1, 1, 2, 2), box(1.5, 1.5, 2.5, 2.5),
    box(4, 1, 6, 1.3), box(4, 2.7, 6, 3), box(4, 1, 4.3, 3), box(5.7, 1, 6, 3),
    box(7.5, 4, 8.5, 4.5),
    box(2.5, 0.2, 3, 0.7), box(3, 0.7, 3.4, 1.1),
)


def test_contains_xy_matches_the_free_space_polygon() -> None:
    ws = Workspace(World(BOUNDARY, OBSTACLES), ROBOT)
    # Few walls: contains_xy would ask the free-space polygon itself; force the boundary + obstacle
    # test used on worlds of more than _TREE_MIN_SEGMENTS walls.
    ws._obstacle_tree = shapely.STRtree(ws.obstacles)
    rng = np.random.default_rng(3)
    pts = rng.uniform([-0.5, -0.5], [8.5, 5.5], (20_000, 2))
    # Points exactly on edges and vertices too (outside the interior for both tests).
    ring_pts = np.concatenate([np.asarray(o, dtype=float) for o in OBSTACLES] + [np.asarray(BOUNDARY)])
    pts = np.concatenate([pts, ring_pts, [[1.25, 1.0], [4.0, 4.0], [5.0, 2.0], [3.0, 0.7]]])
    expected = shapely.contains_xy(ws.free_space, pts[:, 0], pts[:, 1])
    assert np.array_equal(ws.contains_xy(pts[:, 0], pts[:, 1]), expected)
    assert ws.contains_xy([5.0], [2.0])[0]  # the pocket enclosed by the ring of boxes is free
    assert not ws.contains_xy([1.75], [1.75])[0]


def test_contains_xy_on_a_large_world_uses_the_obstacle_test() -> None:
    from tools.bench_plan import hall_mission

    ws = Workspace.from_mission(hall_mission(3000, 1))
    assert ws._obstacle_tree is not None
    pts = np.random.default_rng(4).uniform(ws.bounds[:2], ws.bounds[2:], (20_000, 2))
    expected = shapely.contains_xy(ws.free_space, pts[:, 0], pts[:, 1])
    assert np.array_equal(ws.contains_xy(pts[:, 0], pts[:, 1]), expected)


def test_contains_xy_without_obstacles() -> None:
    ws = Workspace(World(box(0, 0, 2, 1), ()), ROBOT)
    assert ws.contains_xy([0.5, 3.0, 0.0], [0.5, 0.5, 0.5]).tolist() == [True, False, False]
