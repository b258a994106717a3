"""PathClearance (the builder's chunked queries) agrees with Workspace's reference clearance."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.mission import Robot, World
from create_vc.planner.clearance import PathClearance
from create_vc.planner.workspace import Workspace

ROBOT = Robot(radius_m=0.17, safety_margin_m=0.02)


@st.composite
def worlds(draw) -> World:
    obstacles = []
    for _ in range(draw(st.integers(0, 6))):
        x = draw(st.floats(0.2, 5.0))
        y = draw(st.floats(0.2, 3.0))
        w = draw(st.floats(0.05, 1.0))
        h = draw(st.floats(0.05, 1.0))
        if draw(st.booleans()):
            obstacles.append(((x, y), (x + w, y), (x + w, y + h), (x, y + h)))
        else:
            obstacles.append(((x, y), (x + w, y), (x + w / 2, y + h)))
    return World(((0, 0), (6, 0), (6, 4), (0, 4)), tuple(obstacles))


@settings(max_examples=40, deadline=None)
@given(world=worlds(), seed=st.integers(0, 2**31 - 1), step=st.sampled_from([0.01, 0.05, 0.3]))
def test_point_clearance_matches_the_workspace(world: World, seed: int, step: float) -> None:
    ws = Workspace(world, ROBOT)
    fast = PathClearance(ws)
    rng = np.random.default_rng(seed)
    # A coherent walk (like a path) plus scattered points (incoherent chunks).
    walk = np.array([0.3, 0.3]) + np.cumsum(rng.normal(0.0, step, size=(300, 2)) + step / 2, axis=0)
    scattered = rng.uniform([-0.5, -0.5], [6.5, 4.5], size=(150, 2))
    pts = np.vstack((walk, scattered))
    np.testing.assert_allclose(fast.clearance(pts), ws.clearance(pts), atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(world=worlds(), seed=st.integers(0, 2**31 - 1))
def test_segment_clearance_matches_the_workspace_when_free(world: World, seed: int) -> None:
    ws = Workspace(world, ROBOT)
    fast = PathClearance(ws)
    rng = np.random.default_rng(seed)
    for _ in range(25):
        a = rng.uniform([0.0, 0.0], [6.0, 4.0])
        b = a + rng.normal(0.0, 1.0, size=2)
        ref = ws.segment_clearance(a, b)
        got = fast.segment_clearance(a, b)
        if ref >= -ws.inflation_m:  # the segment lies in the free space: values are exact
            assert abs(got - ref) < 1e-9
        else:  # it leaves the free space: both say so
            assert got < -ws.inflation_m + 1e-12


@settings(max_examples=30, deadline=None)
@given(world=worlds(), seed=st.integers(0, 2**31 - 1))
def test_clustered_probes_match_the_workspace(world: World, seed: int) -> None:
    # Small tight clusters far apart (as the corner-arc probes of a whole route): the coarse chunks
    # are too wide, so their points are chunked again, finer (issue 17).
    ws = Workspace(world, ROBOT)
    fast = PathClearance(ws)
    rng = np.random.default_rng(seed)
    centres = rng.uniform([0.0, 0.0], [6.0, 4.0], size=(12, 2))
    pts = (centres[:, None, :] + rng.normal(0.0, 0.02, size=(12, 7, 2))).reshape(-1, 2)
    np.testing.assert_allclose(fast.clearance(pts), ws.clearance(pts), atol=1e-9)


def test_memoized_segment_clearance_is_the_fresh_value() -> None:
    world = World(((0, 0), (6, 0), (6, 4), (0, 4)), (((2.0, 1.0), (3.0, 1.0), (3.0, 2.0), (2.0, 2.0)),))
    ws = Workspace(world, ROBOT)
    fast = PathClearance(ws)
    a, b = np.array([0.5, 0.5]), np.array([5.5, 0.6])
    first = fast.segment_clearance(a, b)
    assert fast.segment_clearance(a.copy(), b.copy()) == first  # from the memo
    assert PathClearance(ws).segment_clearance(a, b) == first  # a fresh engine
    assert abs(first - ws.segment_clearance(a, b)) < 1e-9
    # The nearest wall point is the obstacle's corner (3, 1): |(3 − 0.5)·0.1 − (1 − 0.5)·5| / |(5, 0.1)|
    # from the line (nearer than the wall y = 0, 0.5 m below a).
    assert abs(first - (2.25 / np.hypot(5.0, 0.1) - ws.inflation_m)) < 1e-9


@settings(max_examples=40, deadline=None)
@given(world=worlds(), seed=st.integers(0, 2**31 - 1), step=st.sampled_from([0.003, 0.02, 0.1, 0.5]))
def test_membership_along_a_path_is_the_workspaces(world: World, seed: int, step: float) -> None:
    """PathClearance asks the free-space test only at the start of each run of points that stay within
    the wall-free disc of the point before: the same answers as asking every point, also on walks
    that cross walls, run along them and leave the room."""
    ws = Workspace(world, ROBOT)
    fast = PathClearance(ws)
    rng = np.random.default_rng(seed)
    walk = np.array([0.2, 0.2]) + np.cumsum(rng.normal(0.0, step, size=(400, 2)) + step / 3, axis=0)
    along_wall = np.column_stack((np.linspace(-0.1, 6.1, 50), np.zeros(50)))  # on the boundary
    pts = np.vstack(([[0.1, 0.1]], walk, along_wall, walk[::-1]))  # (0.1, 0.1): free in every world
    want = ws.contains_xy(pts[:, 0], pts[:, 1])
    got = fast._inside(pts, fast.distance(pts))
    assert np.array_equal(got, want)
    assert want[0] and not want[-50 - len(walk)]  # both answers occur
