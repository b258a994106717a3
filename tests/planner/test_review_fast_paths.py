"""Review of issue 17's planner speed-ups against plain, independent references (hypothesis):

- vcgraph._nearest_first is the order of one full lexsort by (distance, index), ties, infinities and
  signed zeros included;
- Workspace.clearance_within is the least GEOS distance to each wall segment, measured one segment at a
  time (not through the tree), whatever the guess;
- roadmap._candidate_edges equals a plain loop over any twin layout, and pyvoronoi's diagrams do have
  the layout (twins 2k/2k + 1, twin an involution) that its fast path relies on;
- smoothing's corner geometry (_turn, _arc_at) and Douglas-Peucker (_simplify) equal the code they
  replaced (b3c965e's, copied below as the reference), bit for bit.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pyvoronoi
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.geometry import ArcSegment
from create_vc.mission import World
from create_vc.planner import smoothing
from create_vc.planner import workspace as workspace_module
from create_vc.planner.roadmap import _candidate_edges
from create_vc.planner.vcgraph import _nearest_first
from create_vc.planner.workspace import Workspace
from tests.support.worlds import ROBOT, box

# ---------------------------------------------------------------------------------------------- order


@settings(max_examples=150, deadline=None)
@given(st.lists(st.sampled_from([0.0, -0.0, 0.5, 1.0, 1.5, 2.0, math.inf]) | st.floats(0.0, 3.0, width=16),
                max_size=300),
       st.data(), st.integers(1, 40))
def test_nearest_first_is_one_full_lexsort(dist_list: list[float], data: st.DataObject, batch: int) -> None:
    dist = np.array(dist_list, dtype=float)
    n = len(dist)
    skip = np.array(data.draw(st.lists(st.integers(0, max(n - 1, 0)), max_size=min(n, 70))) if n else [],
                    dtype=np.intp)
    skipped = set(skip.tolist())
    want = [j for j in sorted(range(n), key=lambda j: (dist_list[j], j)) if j not in skipped]  # plain sort
    assert list(_nearest_first(dist, skip, batch)) == want


# ------------------------------------------------------------------------------------------ clearance


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(0.3, 5.0), st.floats(0.3, 3.0), st.floats(0.05, 0.8)), max_size=5),
       st.integers(0, 2**31 - 1),
       st.sampled_from(["zero", "small", "exact", "large", "inf", "nan", "negative", "mixed"]))
def test_clearance_within_is_the_least_segment_distance(boxes, seed: int, guess: str) -> None:
    obstacles = tuple(box(x, y, min(x + s, 5.8), min(y + s, 3.8)) for x, y, s in boxes)
    world = World(box(0, 0, 6, 4), obstacles)
    saved = workspace_module._TREE_MIN_SEGMENTS
    workspace_module._TREE_MIN_SEGMENTS = 0  # the tree path: the one that uses the guess
    try:
        ws = Workspace(world, ROBOT)
    finally:
        workspace_module._TREE_MIN_SEGMENTS = saved
    rng = np.random.default_rng(seed)
    pts = np.vstack((rng.uniform([-0.5, -0.5], [6.5, 4.5], (60, 2)), ws.wall_segments[:5, 0]))  # 5 on walls
    lines = shapely.linestrings(ws.wall_segments)
    # Reference: every wall segment measured alone, the least kept; the sign from shapely's polygon test.
    unsigned = np.array([min(shapely.distance(shapely.Point(p), line) for line in lines) for p in pts])
    inside = shapely.contains_xy(ws.free_space, pts[:, 0], pts[:, 1])
    want = np.where(inside, unsigned, -unsigned) - ws.inflation_m
    bound = {"zero": np.zeros(len(pts)), "small": unsigned * 0.5, "exact": unsigned,
             "large": unsigned * 3 + 1, "inf": np.full(len(pts), np.inf), "nan": np.full(len(pts), np.nan),
             "negative": -unsigned - 1,
             "mixed": np.where(rng.random(len(pts)) < 0.2, np.inf,
                               unsigned * rng.choice([0.0, 0.9, 1.0, 1.1], len(pts)))}
    got = ws.clearance_within(pts, bound[guess])
    assert np.array_equal(got, want), np.flatnonzero(got != want)


# ------------------------------------------------------------------------------------------ twin pairs


def _plain_candidates(edges: list[SimpleNamespace]) -> list[list[object]]:
    """b3c965e's selection, edge by edge: finite primary edges whose index is below their twin's."""
    keep = [i for i, e in enumerate(edges) if i < e.twin and e.is_primary and e.start >= 0 and e.end >= 0]
    return [[edges[i].start for i in keep], [edges[i].end for i in keep], [edges[i].cell for i in keep],
            [edges[edges[i].twin].cell for i in keep], [bool(edges[i].is_linear) for i in keep]]


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 30), st.integers(0, 2**31 - 1), st.sampled_from(["pairs", "shuffled", "swap_one"]))
def test_candidate_edges_equals_the_plain_loop_for_any_twin_layout(pairs: int, seed: int,
                                                                   layout: str) -> None:
    rng = np.random.default_rng(seed)
    n = 2 * pairs
    order = np.arange(n)
    if layout == "shuffled":
        order = rng.permutation(n)
    elif layout == "swap_one" and n >= 4:  # pairs everywhere but one: the fast path must step aside
        order[[1, 2]] = order[[2, 1]]
    twin = np.empty(n, dtype=int)
    twin[order[0::2]], twin[order[1::2]] = order[1::2], order[0::2]
    edges = [SimpleNamespace(start=int(rng.integers(-1, 9)), end=int(rng.integers(-1, 9)), twin=int(twin[i]),
                             cell=int(rng.integers(0, 20)), is_primary=bool(rng.integers(0, 4)),
                             is_linear=bool(rng.integers(0, 2))) for i in range(n)]
    got = [a.tolist() for a in _candidate_edges(edges)]  # type: ignore[arg-type]
    assert got == _plain_candidates(edges)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 90), st.integers(1, 90), st.integers(1, 9)), min_size=1, max_size=8))
def test_pyvoronoi_diagrams_have_the_twin_layout_the_fast_read_assumes(squares) -> None:
    """Boost stores each edge next to its twin (2k, 2k + 1) and twin is an involution: checked on real
    diagrams, so the fast read is the path taken and gives the full read's result."""
    pv = pyvoronoi.Pyvoronoi(1)
    pv.AddSegment([[0, 0], [100, 0]])
    pv.AddSegment([[100, 0], [100, 100]])
    pv.AddSegment([[100, 100], [0, 100]])
    pv.AddSegment([[0, 100], [0, 0]])
    for x, y, s in squares:
        pv.AddPoint([x, y])
        pv.AddPoint([x + s, y + s])
    pv.Construct()
    edges = pv.GetEdges()
    twin = np.array([e.twin for e in edges])
    assert len(edges) % 2 == 0
    assert np.array_equal(twin[0::2], np.arange(1, len(edges), 2))
    assert np.array_equal(twin[twin], np.arange(len(edges)))
    plain = [SimpleNamespace(start=e.start, end=e.end, twin=e.twin, cell=e.cell, is_primary=e.is_primary,
                             is_linear=e.is_linear) for e in edges]
    assert [a.tolist() for a in _candidate_edges(edges)] == _plain_candidates(plain)


# ------------------------------------------------------------------------------- smoothing (b3c965e)


def _old_unit(v: np.ndarray) -> np.ndarray:
    return v / math.hypot(v[0], v[1])


def _old_turn(prev: np.ndarray, p: np.ndarray, nxt: np.ndarray) -> tuple[float, float]:
    u1, u2 = _old_unit(p - prev), _old_unit(nxt - p)
    cross = u1[0] * u2[1] - u1[1] * u2[0]
    dot = u1[0] * u2[0] + u1[1] * u2[1]
    return math.atan2(abs(cross), dot), (1.0 if cross >= 0.0 else -1.0)


def _old_arc_at(pts: list[np.ndarray], radius: list[float],
                k: int) -> tuple[ArcSegment, np.ndarray, np.ndarray]:
    prev, p, nxt = pts[k - 1], pts[k], pts[k + 1]
    theta, sign = _old_turn(prev, p, nxt)
    r = radius[k]
    u1, u2 = _old_unit(p - prev), _old_unit(nxt - p)
    t_len = r * math.tan(theta / 2.0)
    a, b = p - t_len * u1, p + t_len * u2
    center = a + sign * r * np.array([-u1[1], u1[0]])
    start_angle = math.atan2(a[1] - center[1], a[0] - center[0])
    arc = ArcSegment((float(center[0]), float(center[1])), r, start_angle, sign * theta)
    return arc, a, b


coordinate = st.one_of(st.floats(-50, 50, allow_subnormal=False), st.integers(-3, 3).map(float),
                       st.floats(-1e-6, 1e-6))
point = st.tuples(coordinate, coordinate).map(lambda xy: np.array(xy, dtype=float))


@settings(max_examples=300, deadline=None)
@given(point, point, point, st.floats(0.01, 5.0))
def test_corner_geometry_is_the_old_numpy_arithmetic(prev, p, nxt, r) -> None:
    if not (np.any(p != prev) and np.any(nxt != p)):
        return  # a repeated vertex has no direction (dedupe_polyline removes them first)
    got_turn = smoothing._turn(prev, p, nxt)
    assert [x.hex() for x in map(float, got_turn)] == [float(x).hex() for x in _old_turn(prev, p, nxt)]
    corners = smoothing._Corners([prev, p, nxt], [0.0, r, 0.0], [False, False, False])
    arc, a, b = smoothing._arc_at(corners, 1)
    old_arc, old_a, old_b = _old_arc_at([prev, p, nxt], [0.0, r, 0.0], 1)
    assert repr(arc) == repr(old_arc)
    assert [float(v).hex() for v in (*a, *b)] == [float(v).hex() for v in (*old_a, *old_b)]


def _old_simplify(pts: np.ndarray, field_: object, tolerance_m: float) -> np.ndarray:
    n = len(pts)
    c = np.asarray(field_.clearance(pts), dtype=float)  # type: ignore[attr-defined]
    seg_len = np.hypot(*np.diff(pts, axis=0).T)
    seg_floor = 0.5 * (c[:-1] + c[1:] - seg_len)
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = pts[i], pts[j]
        ab = b - a
        norm = math.hypot(ab[0], ab[1])
        mid = pts[i + 1 : j]
        if norm < 1e-12:
            d = np.hypot(*(mid - a).T)
        else:
            d = np.abs(ab[0] * (mid[:, 1] - a[1]) - ab[1] * (mid[:, 0] - a[0])) / norm
        k = i + 1 + int(np.argmax(d))
        d_max = float(np.max(d))
        if d_max <= tolerance_m and norm > 1e-12:
            proj = (pts[i : j + 1] - a) @ ab / norm
            monotone = bool(np.all(np.diff(proj) >= 0.0))
            if monotone and float(np.min(seg_floor[i:j])) - d_max > smoothing._MIN_FREE_M:
                continue
            if float(field_.segment_clearance(a, b)) > smoothing._MIN_FREE_M:  # type: ignore[attr-defined]
                continue
        keep[k] = True
        stack.append((i, k))
        stack.append((k, j))
    return pts[keep]


class _Field:
    """A made-up clearance field: distance to a circle's rim, and the least of a segment's two ends."""

    def clearance(self, pts: np.ndarray) -> np.ndarray:
        return 2.0 - np.hypot(pts[:, 0] - 1.0, pts[:, 1] - 0.5)

    def segment_clearance(self, a: np.ndarray, b: np.ndarray) -> float:
        return float(np.min(self.clearance(np.array([a, b]))))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.one_of(st.floats(-2, 2), st.sampled_from([0.0, 0.5, 1.0])),
                          st.one_of(st.floats(-2, 2), st.sampled_from([0.0, 0.5, 1.0]))),
                min_size=3, max_size=40),
       st.sampled_from([0.0, 1e-3, 0.05, 0.5, 10.0]), st.booleans())
def test_douglas_peucker_is_the_old_one(xy, tolerance: float, closed: bool) -> None:
    pts = np.array(xy, dtype=float)
    if closed:
        pts[-1] = pts[0]  # the chord of length 0 (hypot branch)
    got = smoothing._simplify(pts, _Field(), tolerance)  # type: ignore[arg-type]
    want = _old_simplify(pts, _Field(), tolerance)
    assert got.shape == want.shape and np.array_equal(got, want)
