"""Segments, simplification and corner fillets: tangency, radius, fitting, stop-and-turn fallbacks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from create_vc.planner.trajectory import (
    ArcSegment,
    LineSegment,
    TurnInPlace,
    fillet_route,
    simplify_polyline,
    wrap_angle,
)


class OpenField:
    """Clearance everywhere the same: no obstacle matters."""

    def clearance(self, points):
        return np.full(np.asarray(points).reshape(-1, 2).shape[0], 5.0)


class DiscField:
    """Clearance to a few disc obstacles (centre, radius) for a point robot."""

    def __init__(self, discs):
        self.discs = np.asarray(discs, dtype=float)

    def clearance(self, points):
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        d = np.hypot(p[:, None, 0] - self.discs[None, :, 0], p[:, None, 1] - self.discs[None, :, 1])
        return np.min(d - self.discs[None, :, 2], axis=1)


def _end_point(seg):
    return seg.point_at(seg.length_m)[0]


def _heading_end(seg):
    return seg.end_heading_rad if isinstance(seg, TurnInPlace) else float(seg.heading_at(seg.length_m)[0])


def _heading_start(seg):
    return seg.start_heading_rad if isinstance(seg, TurnInPlace) else float(seg.heading_at(0.0)[0])


def _assert_continuous(segs, start, end):
    np.testing.assert_allclose(segs[0].point_at(0.0)[0], start, atol=1e-9)
    np.testing.assert_allclose(_end_point(segs[-1]), end, atol=1e-9)
    for a, b in zip(segs[:-1], segs[1:], strict=True):
        np.testing.assert_allclose(_end_point(a), b.point_at(0.0)[0], atol=1e-9)
        assert abs(wrap_angle(_heading_start(b) - _heading_end(a))) < 1e-9


def test_line_segment_basics() -> None:
    seg = LineSegment((0.0, 0.0), (3.0, 4.0))
    assert seg.length_m == 5.0
    np.testing.assert_allclose(seg.point_at([0.0, 2.5, 5.0]), [[0, 0], [1.5, 2.0], [3, 4]])
    assert seg.heading_at([1.0])[0] == pytest.approx(math.atan2(4, 3))
    assert seg.curvature_at([0.0, 1.0]).tolist() == [0.0, 0.0]


@pytest.mark.parametrize("sweep", [math.pi / 2, -math.pi / 2, 2.5, -0.3])
def test_arc_points_headings_and_curvature_agree(sweep: float) -> None:
    arc = ArcSegment((1.0, 2.0), 0.5, 0.7, sweep)
    assert arc.length_m == pytest.approx(0.5 * abs(sweep))
    s = np.linspace(0.0, arc.length_m, 50)
    p = arc.point_at(s)
    np.testing.assert_allclose(np.hypot(p[:, 0] - 1.0, p[:, 1] - 2.0), 0.5)
    # The heading is the direction of motion: compare with a finite difference of the points.
    h = 1e-6
    d = (arc.point_at(s[1:-1] + h) - arc.point_at(s[1:-1] - h)) / (2 * h)
    np.testing.assert_allclose(np.arctan2(d[:, 1], d[:, 0]), arc.heading_at(s[1:-1]), atol=1e-6)
    assert arc.curvature_at([0.0])[0] == pytest.approx(math.copysign(2.0, sweep))


def test_turn_in_place_has_no_length() -> None:
    turn = TurnInPlace((1.0, 1.0), 3.0, 0.5)
    assert turn.length_m == 0.0
    assert turn.end_heading_rad == pytest.approx(wrap_angle(3.5))
    np.testing.assert_allclose(turn.point_at([0.0, 1.0]), [[1, 1], [1, 1]])


@settings(max_examples=80, deadline=None)
@given(
    heading=st.floats(-math.pi, math.pi),
    turn=st.floats(-2.6, 2.6).filter(lambda x: abs(x) > 0.01),
    len1=st.floats(1.0, 3.0),
    len2=st.floats(1.0, 3.0),
    radius=st.floats(0.1, 0.3),
)
def test_single_corner_fillet_is_tangent_with_the_radius(heading, turn, len1, len2, radius) -> None:
    assume(radius * math.tan(abs(turn) / 2) < min(len1, len2))
    a = np.array([0.0, 0.0])
    b = a + len1 * np.array([math.cos(heading), math.sin(heading)])
    c = b + len2 * np.array([math.cos(heading + turn), math.sin(heading + turn)])
    segs = fillet_route(np.array([a, b, c]), [radius] * 3, radius, OpenField())
    _assert_continuous(segs, a, c)
    arcs = [g for g in segs if isinstance(g, ArcSegment)]
    assert len(arcs) == 1 and not any(isinstance(g, TurnInPlace) for g in segs)
    arc = arcs[0]
    assert arc.radius_m == pytest.approx(radius)
    assert arc.sweep_rad == pytest.approx(turn, abs=1e-9)
    # Tangent points are R·tan(θ/2) from the corner on each side; the centre is R from both lines.
    t_len = radius * math.tan(abs(turn) / 2)
    np.testing.assert_allclose(np.hypot(*(arc.point_at(0.0)[0] - b)), t_len, atol=1e-9)
    np.testing.assert_allclose(np.hypot(*(_end_point(arc) - b)), t_len, atol=1e-9)
    for p, q in ((a, b), (b, c)):
        u = (q - p) / np.hypot(*(q - p))
        dist = abs(u[0] * (arc.center[1] - p[1]) - u[1] * (arc.center[0] - p[0]))
        assert dist == pytest.approx(radius, abs=1e-9)
    # The fillet cuts the corner by R(1/cos(θ/2) − 1) at most.
    mid = arc.point_at(arc.length_m / 2)[0]
    assert np.hypot(*(mid - b)) == pytest.approx(radius * (1 / math.cos(abs(turn) / 2) - 1), abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(
    turns=st.lists(st.floats(-2.0, 2.0), min_size=1, max_size=6),
    lengths=st.lists(st.floats(0.05, 1.5), min_size=7, max_size=7),
)
def test_any_polyline_gives_continuous_geometry_with_min_radius(turns, lengths) -> None:
    pts = [np.array([0.0, 0.0])]
    h = 0.0
    for k, length in enumerate(lengths[: len(turns) + 1]):
        pts.append(pts[-1] + length * np.array([math.cos(h), math.sin(h)]))
        if k < len(turns):
            h += turns[k]
    pts_arr = np.array(pts)
    segs = fillet_route(pts_arr, [0.3] * len(pts), 0.3, OpenField())
    _assert_continuous(segs, pts_arr[0], pts_arr[-1])
    for g in segs:
        if isinstance(g, ArcSegment):
            assert g.radius_m >= 0.3 - 1e-12


def test_short_middle_segment_merges_two_corners_into_one() -> None:
    # Two 45° left turns 5 cm apart: no room for two 0.3 m arcs; one 90° corner replaces them.
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [2.035355, 0.035355], [2.035355, 2.0]])
    segs = fillet_route(pts, [0.3] * 4, 0.3, OpenField())
    arcs = [g for g in segs if isinstance(g, ArcSegment)]
    assert len(arcs) == 1 and arcs[0].sweep_rad == pytest.approx(math.pi / 2, abs=1e-6)
    assert arcs[0].radius_m == pytest.approx(0.3)
    _assert_continuous(segs, pts[0], pts[-1])


class WallField:
    """Clearance to one thin wall segment, for a point robot."""

    def __init__(self, a, b):
        self.a, self.b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)

    def clearance(self, points):
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        ab = self.b - self.a
        t = np.clip((p - self.a) @ ab / (ab @ ab), 0.0, 1.0)
        return np.hypot(*(p - (self.a + t[:, None] * ab)).T)


def test_u_turn_around_a_wall_end_becomes_stop_and_turns() -> None:
    # Out along y = 0, around the end of a wall at y = 0.05, back along y = 0.1: no room for 0.3 m
    # arcs, no merge (parallel legs), no shortcut (it would cross the wall).
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.1], [0.0, 0.1]])
    segs = fillet_route(pts, [0.3] * 4, 0.3, WallField([-1.0, 0.05], [0.95, 0.05]))
    assert [type(g) for g in segs] == [LineSegment, TurnInPlace, LineSegment, TurnInPlace, LineSegment]
    _assert_continuous(segs, pts[0], pts[-1])


def test_arc_that_would_hit_an_obstacle_becomes_a_stop_and_turn() -> None:
    # A disc sits just inside the corner: the 0.3 m fillet would cut through it.
    field = DiscField([[1.9, 0.1, 0.03]])
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    segs = fillet_route(pts, [0.3] * 3, 0.3, field)
    assert [type(g) for g in segs] == [LineSegment, TurnInPlace, LineSegment]
    assert segs[1].sweep_rad == pytest.approx(math.pi / 2)


def test_simplify_collapses_a_dense_gentle_curve_within_tolerance() -> None:
    x = np.linspace(0.0, 2.0, 101)
    pts = np.column_stack((x, 0.05 * x**2))
    out = simplify_polyline(pts, OpenField(), tolerance_m=0.01)
    assert 2 < len(out) < 20
    np.testing.assert_allclose(out[0], pts[0])
    np.testing.assert_allclose(out[-1], pts[-1])
    # Every original point is within the tolerance of the simplified polyline.
    for p in pts:
        d = min(_point_segment_distance(p, out[i], out[i + 1]) for i in range(len(out) - 1))
        assert d <= 0.01 + 1e-12


def test_simplify_keeps_a_detour_around_an_obstacle() -> None:
    # A straight chord from start to end would pass through the disc at (1, 0).
    pts = np.array([[0.0, 0.0], [0.5, 0.02], [1.0, 0.02], [1.5, 0.02], [2.0, 0.0]])
    out = simplify_polyline(pts, DiscField([[1.0, -0.1, 0.1]]), tolerance_m=0.05)
    assert len(out) > 2


def _point_segment_distance(p, a, b) -> float:
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
    return float(np.hypot(*(p - (a + t * ab))))
