"""Roadmap (GVD): edges in free space, clearance profiles exact, agreement with a sampled Voronoi diagram."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from scipy.spatial import Voronoi

from create_vc.errors import InputError
from create_vc.mission import World
from create_vc.planner.roadmap import Roadmap, build_roadmap, choose_scaling_factor
from create_vc.planner.workspace import Workspace
from tests.support.worlds import ROBOT, box, brute_distance, random_worlds

FIG16_LIKE = World(box(0, 0, 6, 4),
                   (box(1, 1, 2, 2.5), ((3, 1), (4.5, 0.8), (3.8, 2.2)), box(4.6, 2.8, 5.2, 3.4)))


def check_roadmap(ws: Workspace, rm: Roadmap) -> None:
    """Invariants every roadmap must satisfy, checked against independent brute force."""
    free = ws.free_space.buffer(1e-7)
    for i, e in enumerate(rm.edges):
        assert e.points.shape == (len(e.clearance), 2) and len(e.points) >= 2
        assert e.u != e.v, "no self-loops"
        np.testing.assert_allclose(e.points[0], rm.nodes[e.u], atol=1e-9)
        np.testing.assert_allclose(e.points[-1], rm.nodes[e.v], atol=1e-9)
        assert free.covers(shapely.LineString(e.points)), f"edge {i} leaves the free space"
        brute = brute_distance(ws.world, e.points) - ws.inflation_m
        np.testing.assert_allclose(e.clearance, brute, atol=1e-3)
        # Between polyline points the linearly interpolated profile stays within 1 mm of the truth.
        s = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(e.points, axis=0).T))])
        fine = np.linspace(0, s[-1], 8 * len(s))
        pts = np.column_stack([np.interp(fine, s, e.points[:, 0]), np.interp(fine, s, e.points[:, 1])])
        truth = brute_distance(ws.world, pts) - ws.inflation_m
        assert np.max(np.abs(np.interp(fine, s, e.clearance) - truth)) <= 1e-3
        assert np.max(np.hypot(*np.diff(e.points, axis=0).T)) <= 0.02 + 1e-9
        assert e.saddle_clearance_m == e.clearance.min()
        assert e.clearance[e.saddle_index] <= e.saddle_clearance_m + 1e-6
        assert e.length_m == pytest.approx(s[-1])
        assert e.clearance.min() + ws.inflation_m > 0, "spokes into corners (distance 0) are pruned"
    node_truth = brute_distance(ws.world, rm.nodes) - ws.inflation_m
    np.testing.assert_allclose(rm.node_clearance, node_truth, atol=1e-6)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_worlds())
def test_random_worlds_edges_lie_in_free_space_with_exact_clearance(world: World) -> None:
    ws = Workspace(world, ROBOT)
    rm = build_roadmap(ws)
    check_roadmap(ws, rm)
    # Every free-space component big enough for a GVD edge has one: the roadmap is not lost.
    if not rm.edges:
        assert len(rm.nodes) <= 1


def sampled_voronoi_ridges(ws: Workspace, step: float) -> np.ndarray:
    """Interior ridges of scipy's Voronoi diagram of points sampled every ``step`` along the walls.

    Ridges between samples of one wall segment or of two segments sharing an end (corner spokes, the
    same bisectors the roadmap prunes) are dropped, as are ridges leaving the free space.
    """
    segs = ws.wall_segments
    pts, owner = [], []
    for i, (a, b) in enumerate(segs):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / step)))
        pts.append(a + (np.arange(n) / n)[:, None] * (b - a))
        owner += [i] * n
    samples, owners = np.concatenate(pts), np.array(owner)
    touching: dict[tuple[float, float], set[int]] = {}
    for i, (a, b) in enumerate(segs):
        for p in (a, b):
            touching.setdefault((round(p[0], 9), round(p[1], 9)), set()).add(i)
    neighbours: dict[int, set[int]] = {i: set() for i in range(len(segs))}
    for group in touching.values():
        for i in group:
            neighbours[i] |= group
    vor = Voronoi(samples)
    kept = []
    for (p, q), (r, s) in zip(vor.ridge_points, vor.ridge_vertices, strict=True):
        if r < 0 or s < 0 or owners[q] in neighbours[owners[p]]:
            continue
        a, b = vor.vertices[r], vor.vertices[s]
        if ws.free_space.contains(shapely.LineString([a, b])):
            kept.append((a, b))
    return np.array(kept)


@pytest.mark.parametrize("world", [
    FIG16_LIKE,
    World(box(0, 0, 5, 3),
          (box(0.8, 0.8, 1.6, 2.2), box(2.2, 0.0, 2.8, 1.2), ((3.4, 1.8), (4.2, 1.6), (3.9, 2.5)))),
], ids=["fig16-like", "wall-touching"])
def test_gvd_matches_sampled_scipy_voronoi(world: World) -> None:
    ws = Workspace(world, ROBOT)
    rm = build_roadmap(ws)
    ridges = sampled_voronoi_ridges(ws, step=0.02)
    ours = shapely.MultiLineString([e.points for e in rm.edges])
    theirs = shapely.MultiLineString([list(r) for r in ridges])
    ridge_mids = shapely.points(0.5 * (ridges[:, 0] + ridges[:, 1]))
    assert np.max(shapely.distance(ours, ridge_mids)) < 0.003  # every sampled ridge is on our GVD
    our_points = shapely.points(np.concatenate([e.points for e in rm.edges]))
    assert np.max(shapely.distance(theirs, our_points)) < 0.003  # and every GVD point on a sampled ridge


def test_ring_around_single_obstacle_has_a_node_at_each_clearance_maximum() -> None:
    # Obstacle x 1..1.6, y 1..2 in a 4 x 3 room: 1 m corridors left, below and above, 2.4 m to the right.
    ws = Workspace(World(box(0, 0, 4, 3), (box(1, 1, 1.6, 2),)), ROBOT)
    rm = build_roadmap(ws)
    check_roadmap(ws, rm)
    # The ring's maxima: the two left corners (equidistant from two walls and a corner of the obstacle)
    # and the middle of the open right part; one edge through each corridor between them.
    assert len(rm.edges) == 3 and len(rm.nodes) == 3
    corners = np.array([[2 - np.sqrt(2), 2 - np.sqrt(2)], [2 - np.sqrt(2), 1 + np.sqrt(2)]])
    for corner in corners:
        assert np.min(np.hypot(*(rm.nodes - corner).T)) < 1e-6
    assert sorted(round(e.saddle_clearance_m + 0.17, 6) for e in rm.edges) == [0.5, 0.5, 0.5]
    g = rm.graph()
    assert g.number_of_edges() == 3 and sorted(d["index"] for _, _, d in g.edges(data=True)) == [0, 1, 2]


def test_two_passages_have_their_known_saddles() -> None:
    # A wall splits the room except for a 0.6 m gap at the bottom and a 1.2 m gap at the top.
    world = World(box(0, 0, 4, 4), (box(1.9, 0.6, 2.1, 2.8),))
    ws = Workspace(world, ROBOT)
    rm = build_roadmap(ws)
    check_roadmap(ws, rm)
    distances = sorted(e.saddle_clearance_m + 0.17 for e in rm.edges)
    assert distances[0] == pytest.approx(0.3, abs=1e-6)  # half of the 0.6 m gap
    assert any(d == pytest.approx(0.6, abs=1e-6) for d in distances)


ROBUSTNESS = {
    "touching-obstacles": World(box(0, 0, 6, 4),
                                (box(1, 1, 2, 2), box(2, 1.5, 3, 2.5), ((3, 2.5), (3.5, 3), (3, 3.2)))),
    "obstacle-on-wall": World(box(0, 0, 6, 4),
                              (box(2, 0, 3, 1.5), ((4, 4), (4.5, 3), (5, 4)), box(0, 3.5, 0.5, 4))),
    "corner-touches-wall": World(box(0, 0, 6, 4), (((2, 0), (3, 1), (2, 2), (1, 1)),)),
    "collinear": World(((0, 0), (2, 0), (4, 0), (6, 0), (6, 4), (3, 4), (0, 4), (0, 2)),
                       (box(1, 1, 2, 2), box(3, 1, 4, 2), box(2, 1.2, 3, 1.8))),
    "very-short-edges": World(box(0, 0, 6, 4), (((1, 1), (2, 1), (2, 1.0001), (2.000001, 2), (1, 2)),
                                                ((3, 1), (4, 1), (4, 2), (3.00001, 2), (3, 1.99999)))),
    "overlapping": World(box(0, 0, 6, 4), (box(1, 1, 3, 2), box(2, 0.5, 2.5, 3), box(2.2, 1.2, 4, 1.4))),
    "far-from-origin": World(tuple((x + 10_000.0, y + 10_000.0) for x, y in box(0, 0, 6, 4)),
                             (tuple((x + 10_000.0, y + 10_000.0) for x, y in box(1, 1, 2, 2.5)),)),
    "many-obstacles": World(box(0, 0, 13, 13), tuple(box(1 + 2 * i, 1 + 2 * j, 2 + 2 * i, 1.8 + 2 * j)
                                                     for i in range(6) for j in range(6))),
}


@pytest.mark.parametrize("name", list(ROBUSTNESS))
def test_robustness_cases_build_valid_roadmaps(name: str) -> None:
    ws = Workspace(ROBUSTNESS[name], ROBOT)
    rm = build_roadmap(ws)
    assert rm.edges, "the room has space for a roadmap"
    check_roadmap(ws, rm)


def test_far_from_origin_equals_translated_roadmap() -> None:
    near = build_roadmap(Workspace(World(box(0, 0, 6, 4), (box(1, 1, 2, 2.5),)), ROBOT))
    far = build_roadmap(Workspace(ROBUSTNESS["far-from-origin"], ROBOT))
    assert len(near.edges) == len(far.edges)
    far_lengths = sorted(e.length_m for e in far.edges)
    assert sorted(e.length_m for e in near.edges) == pytest.approx(far_lengths, abs=1e-6)
    np.testing.assert_allclose(np.sort(near.nodes, axis=0) + 10_000.0, np.sort(far.nodes, axis=0), atol=1e-6)


def test_square_room_without_obstacles_keeps_its_centre() -> None:
    rm = build_roadmap(Workspace(World(box(0, 0, 3, 3)), ROBOT))
    assert rm.edges == ()
    np.testing.assert_allclose(rm.nodes, [[1.5, 1.5]], atol=1e-6)


def test_scaling_factor_fits_int32() -> None:
    assert choose_scaling_factor(10.0) == 10**5
    assert choose_scaling_factor(50_000.0) == 10**4
    assert choose_scaling_factor(2e6) == 100
    with pytest.raises(InputError):
        choose_scaling_factor(2e9)


def test_narrow_gap_edges_are_kept_with_negative_saddle() -> None:
    # A 0.2 m gap between two boxes is narrower than the 0.34 m robot: kept, saddle clearance < 0.
    world = World(box(0, 0, 4, 3), (box(1, 0.5, 1.9, 2.5), box(2.1, 0.5, 3, 2.5)))
    rm = build_roadmap(Workspace(world, ROBOT))
    narrow = [e for e in rm.edges if e.saddle_clearance_m < 0]
    assert len(narrow) == 1
    assert narrow[0].saddle_clearance_m == pytest.approx(0.1 - 0.17, abs=1e-6)
