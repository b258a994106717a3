"""Workspace: signed distance, clearance, safe speed and segment queries against brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.mission import Robot, World
from create_vc.planner.workspace import Workspace
from tests.support.worlds import ROBOT, box, brute_distance

WORLD = World(box(0, 0, 6, 4),
              (box(1, 1, 2, 2), box(1.5, 1.5, 2.5, 2.5), ((4, 0), (5, 0), (4.5, 1)), box(3, 3, 3.5, 3.5)))
WS = Workspace(WORLD, ROBOT)

points = st.tuples(st.floats(-1, 7), st.floats(-1, 5))


def test_obstacles_are_merged_and_free_space_is_boundary_minus_them() -> None:
    assert len(WS.obstacles) == 3  # the two overlapping boxes become one
    expected = 24 - (1 + 1 - 0.25) - 0.5 - 0.25
    assert WS.free_space.area == pytest.approx(expected)
    assert WS.bounds == (0.0, 0.0, 6.0, 4.0)
    assert WS.inflation_m == pytest.approx(0.17)


@settings(max_examples=200, deadline=None)
@given(st.lists(points, min_size=1, max_size=20))
def test_signed_distance_matches_brute_force(pts) -> None:
    p = np.array(pts)
    d = WS.distance(p)
    inside = np.array([WS.free_space.contains(shapely.Point(q)) for q in p])
    truth = brute_distance(WORLD, p)
    # Brute force uses the obstacles as written; inside the free space both are the nearest edge.
    np.testing.assert_allclose(np.abs(d[inside]), truth[inside], atol=1e-9)
    assert np.all(d[inside] >= 0) and np.all(d[~inside] <= 0)


def test_scalar_and_vector_shapes() -> None:
    assert np.ndim(WS.distance([0.5, 0.5])) == 0
    assert WS.distance([[0.5, 0.5], [3, 2]]).shape == (2,)
    assert WS.clearance_at(0.5, 0.5) == pytest.approx(0.5 - 0.17)
    assert WS.distance([1.25, 1.1]) == pytest.approx(-0.1)  # inside an obstacle: negative


def test_speed_limit_is_inverse_braking_distance_capped() -> None:
    c = np.array([0.0, 0.1, 0.3, 2.0])
    pts = np.column_stack([np.full(4, 3.0), 0.17 + c])  # above the floor at x = 3, far from obstacles
    v = WS.speed_limit(pts)
    expected = np.minimum(np.sqrt(2 * 0.1 * WS.clearance(pts)), 0.5)
    np.testing.assert_allclose(v, np.where(WS.clearance(pts) > 0, expected, 0), atol=1e-12)
    np.testing.assert_allclose(WS.braking_distance(v), np.minimum(WS.clearance(pts), 0.5**2 / 0.2), atol=1e-9)
    assert WS.speed_limit([1.5, 1.5]) == 0.0  # in an obstacle


def test_reaction_time_and_margin_enter_the_limit() -> None:
    robot = Robot(radius_m=0.17, max_speed_mps=0.5, accel_mps2=0.2, decel_mps2=0.2, reaction_time_s=0.5,
                  safety_margin_m=0.05)
    ws = Workspace(WORLD, robot)
    c = ws.clearance_at(3.0, 0.6)
    assert c == pytest.approx(0.6 - 0.22)
    v = float(ws.speed_limit([3.0, 0.6]))
    assert v * v / (2 * 0.2) + 0.5 * v == pytest.approx(c)


@settings(max_examples=60, deadline=None)
@given(points, points)
def test_segment_clearance_is_the_minimum_along_the_segment(a, b) -> None:
    t = np.linspace(0, 1, 2001)[:, None]
    samples = np.asarray(a) + t * (np.asarray(b) - np.asarray(a))
    sampled = float(np.min(WS.clearance(samples)))
    exact = WS.segment_clearance(a, b)
    if sampled >= 0.0:  # wholly in free space: exact, and no sample can be below it
        assert exact <= sampled + 1e-9
        step = math.dist(a, b) / 2000
        assert exact >= sampled - step - 1e-9
        assert WS.is_free_segment(a, b) == (exact >= 0)
    if np.min(WS.distance(samples)) < -1e-6:  # the segment leaves the free space
        assert exact < 0 and not WS.is_free_segment(a, b)


def test_segment_through_wall_is_not_free() -> None:
    assert not WS.is_free_segment([0.5, 1.5], [3.0, 1.5])  # through the merged obstacle
    assert WS.is_free_segment([0.5, 0.5], [0.5, 3.5])
    assert WS.segment_clearance([0.5, 0.5], [0.5, 3.5]) == pytest.approx(0.5 - 0.17)
    assert not WS.is_free_segment([0.1, 0.5], [0.1, 3.5])  # free of walls, but the disc does not fit


def test_c_free_space_is_where_clearance_is_non_negative() -> None:
    pts = np.random.default_rng(3).uniform([0, 0], [6, 4], (400, 2))
    inside = shapely.contains_xy(WS.c_free_space, pts[:, 0], pts[:, 1])
    c = WS.clearance(pts)
    decided = np.abs(c) > 1e-3  # the buffer's arcs are polygonal: ignore points within 1 mm of its edge
    assert np.array_equal(inside[decided], c[decided] > 0)
