"""Workspace internals: nearest-wall distances from the STRtree, and obstacle merging without a union."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.mission import World
from create_vc.planner import workspace as workspace_module
from create_vc.planner.workspace import Workspace, _merge_obstacles
from tests.support.worlds import ROBOT, box


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(0.3, 5.0), st.floats(0.3, 3.0), st.floats(0.1, 0.8)), max_size=6),
       st.integers(0, 2**31 - 1))
def test_tree_distance_equals_the_distance_to_the_whole_wall(boxes, seed) -> None:
    obstacles = tuple(box(x, y, min(x + s, 5.8), min(y + s, 3.8)) for x, y, s in boxes)
    world = World(box(0, 0, 6, 4), obstacles)
    saved = workspace_module._TREE_MIN_SEGMENTS
    workspace_module._TREE_MIN_SEGMENTS = 0  # force the tree path on this small world
    try:
        ws = Workspace(world, ROBOT)
    finally:
        workspace_module._TREE_MIN_SEGMENTS = saved
    assert ws._tree is not None
    pts = np.random.default_rng(seed).uniform([-0.5, -0.5], [6.5, 4.5], (200, 2))
    truth = shapely.distance(ws.walls, shapely.points(pts))
    np.testing.assert_allclose(ws._unsigned_distance(pts), truth, rtol=0, atol=1e-12)
    np.testing.assert_allclose(Workspace(world, ROBOT)._unsigned_distance(pts), truth, rtol=0, atol=1e-12)


def test_merge_is_the_union_for_disjoint_and_for_overlapping_obstacles() -> None:
    disjoint = [shapely.Polygon(box(1, 1, 2, 2)), shapely.Polygon(box(3, 1, 4, 2))]
    touching = [*disjoint, shapely.Polygon(box(2, 1.5, 3, 1.8))]  # touches both: one blob
    for polys in (disjoint, touching):
        merged = _merge_obstacles(polys)
        assert shapely.equals(merged, shapely.unary_union(polys))
    assert len(shapely.get_parts(_merge_obstacles(touching))) == 1
    assert len(shapely.get_parts(_merge_obstacles(disjoint))) == 2


@settings(max_examples=20, deadline=None)
@given(st.lists(st.tuples(st.floats(0.3, 5.0), st.floats(0.3, 3.0), st.floats(0.1, 0.8)), max_size=6),
       st.integers(0, 2**31 - 1), st.sampled_from([0.0, 0.5, 1.0, 1.5, 20.0]))
def test_clearance_within_is_clearance_whatever_the_guess(boxes, seed, guess_factor) -> None:
    """The same floats as Workspace.clearance, with guesses too small (fallback), exact and too large."""
    obstacles = tuple(box(x, y, min(x + s, 5.8), min(y + s, 3.8)) for x, y, s in boxes)
    world = World(box(0, 0, 6, 4), obstacles)
    saved = workspace_module._TREE_MIN_SEGMENTS
    workspace_module._TREE_MIN_SEGMENTS = 0  # the tree path (the only one that uses the guess)
    try:
        ws = Workspace(world, ROBOT)
    finally:
        workspace_module._TREE_MIN_SEGMENTS = saved
    rng = np.random.default_rng(seed)
    pts = rng.uniform([-0.5, -0.5], [6.5, 4.5], (150, 2))
    truth = shapely.distance(ws.walls, shapely.points(pts))
    guess = truth * guess_factor * rng.uniform(0.9, 1.1, len(pts))
    want = ws.clearance(pts)
    got = ws.clearance_within(pts, guess)
    assert got.dtype == want.dtype and np.array_equal(got, want)
    assert np.array_equal(Workspace(world, ROBOT).clearance_within(pts, guess), want)  # no tree: the same
