"""Bulk sampling of parabolic GVD arcs: points on the parabola, chord and sagitta bounds, apex, end points."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.planner.roadmap import _parabola_pieces

MAX_CHORD = 0.02
SAGITTA = 0.00025

arc = st.tuples(
    st.floats(0.01, 3.0),  # focus height p above the directrix
    st.floats(-4.0, 4.0),  # w at the start (u - u_f)/p
    st.floats(-4.0, 4.0),  # w at the end
    st.floats(0.0, 2 * math.pi),  # directrix direction
    st.floats(-20.0, 20.0),  # offset of the scene
)


@settings(max_examples=60, deadline=None)
@given(st.lists(arc, min_size=1, max_size=4))
def test_parabola_pieces_lie_on_the_arc_within_the_chord_bounds(arcs) -> None:
    focus, sa, sb, p0, p1, heights, ws = [], [], [], [], [], [], []
    for p, w0, w1, angle, offset in arcs:
        if abs(w1 - w0) * p < 1e-4:
            w1 = w0 + 0.5
        t = np.array([math.cos(angle), math.sin(angle)])
        n = np.array([-t[1], t[0]])
        a = np.array([offset, -offset]) - 10.0 * t
        uf = 10.0 + 0.3
        f = a + uf * t + p * n

        def on(w: float, a=a, t=t, n=n, uf=uf, p=p) -> np.ndarray:
            return a + (uf + p * w) * t + 0.5 * p * (w * w + 1.0) * n

        focus.append(f)
        sa.append(a)
        sb.append(a + 30.0 * t)
        p0.append(on(w0))
        p1.append(on(w1))
        heights.append(p)
        ws.append((w0, w1))
    arrays = [np.array(x) for x in (focus, sa, sb, p0, p1)]
    pts, counts = _parabola_pieces(*arrays, MAX_CHORD, SAGITTA)
    assert counts.sum() == len(pts)
    start = 0
    for k, c in enumerate(counts):
        poly = pts[start : start + c]
        start += c
        np.testing.assert_array_equal(poly[0], arrays[3][k])
        np.testing.assert_array_equal(poly[-1], arrays[4][k])
        t = (arrays[2][k] - arrays[1][k]) / 30.0
        n = np.array([-t[1], t[0]])
        to_focus = np.hypot(*(poly - arrays[0][k]).T)
        to_line = (poly - arrays[1][k]) @ n
        np.testing.assert_allclose(to_focus, to_line, atol=1e-9 * (1.0 + to_line.max()))
        chords = np.hypot(*np.diff(poly, axis=0).T)
        assert chords.max() <= MAX_CHORD * (1 + 1e-9) + 1e-12
        u = (poly - arrays[1][k]) @ t
        assert np.all(np.diff(u) * np.sign(ws[k][1] - ws[k][0]) > 0), "monotone along the directrix"
        # Steps along the directrix ≤ √(8·p·sagitta): the chord's sagitta h²/(8p√(1+w²)) ≤ sagitta.
        assert np.abs(np.diff(u)).max() <= math.sqrt(8.0 * heights[k] * SAGITTA) * (1 + 1e-9) + 1e-12
        mid = 0.5 * (poly[:-1] + poly[1:])
        # Focus distance minus directrix distance at chord middles: at most twice the chord's sagitta.
        sag = np.abs(np.hypot(*(mid - arrays[0][k]).T) - (mid - arrays[1][k]) @ n)
        assert sag.max() <= 2.0 * SAGITTA * (1 + 1e-6) + 1e-12
        w0, w1 = ws[k]
        if w0 * w1 < 0 and min(abs(w0), abs(w1)) * heights[k] > 1e-9:
            apex = arrays[0][k] - 0.5 * heights[k] * n  # the apex lies half way from focus to directrix
            assert np.min(np.hypot(*(poly - apex).T)) < 1e-9


def test_no_arcs_gives_no_points() -> None:
    empty = np.zeros((0, 2))
    pts, counts = _parabola_pieces(empty, empty, empty, empty, empty, MAX_CHORD, SAGITTA)
    assert pts.shape == (0, 2) and counts.size == 0
