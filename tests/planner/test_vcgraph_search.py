"""VcGraph: critical points, cells, G^v, the paper search, candidates, and the unreachable-goal error."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from create_vc.errors import PlanningError
from create_vc.mission import Pose, World
from create_vc.planner.roadmap import build_roadmap
from create_vc.planner.vcgraph import (
    build_vcgraph,
    candidate_routes,
    connect_endpoints,
    plan_routes,
    search_paper,
    shortest_route,
)
from create_vc.planner.workspace import Workspace
from tests.support.worlds import ROBOT, box

# A 6 m x 4 m room split by a wall (x 2.9..3.1) with a 0.6 m gap at the bottom and a 1.0 m gap at the top.
TWO_PASSAGES = World(box(0, 0, 6, 4), (box(2.9, 0.6, 3.1, 3.0),))
START, GOAL = Pose(1.0, 0.8), Pose(5.0, 0.8)
V_BOTTOM = math.sqrt(2 * 0.1 * (0.3 - 0.17))  # saddle speeds: v = sqrt(2 a c), c = gap/2 - radius
V_TOP = math.sqrt(2 * 0.1 * (0.5 - 0.17))


def two_passages() -> tuple[Workspace, object]:
    ws = Workspace(TWO_PASSAGES, ROBOT)
    return ws, build_roadmap(ws)


def test_critical_points_and_cells_of_two_passages() -> None:
    ws, rm = two_passages()
    vc = build_vcgraph(rm, ws)
    saddles = sorted(p.speed_mps for p in vc.critical_points if p.kind == "I")
    assert saddles == pytest.approx([V_BOTTOM, V_TOP], abs=1e-6)
    bottom = next(p for p in vc.critical_points if p.kind == "I" and p.speed_mps < 0.2)
    assert (bottom.x_m, bottom.y_m) == pytest.approx((3.0, 0.3), abs=1e-6)
    maxima = [p for p in vc.critical_points if p.kind == "II"]
    # The two rooms' clearance maxima: 1.45 m from the walls, above v_max, so capped at 0.5 m/s.
    assert len(maxima) == 2
    assert [p.clearance_m for p in maxima] == pytest.approx([1.45 - 0.17] * 2, abs=1e-6)
    assert all(p.speed_mps == pytest.approx(0.5) for p in maxima)
    for p in maxima:
        stack = vc.cells[p.node]
        bounds = [v for c in stack for v in (c.speed_low_mps, c.speed_high_mps)]
        assert bounds == pytest.approx([0, V_BOTTOM, V_BOTTOM, V_TOP, V_TOP, 0.5], abs=1e-6)
    g = vc.graph
    assert g.number_of_nodes() == 6
    kinds = [d["kind"] for _, _, d in g.edges(data=True)]
    assert kinds.count("B") == 2 * 2 * 2  # two stacks of three cells, both directions
    assert kinds.count("A") == 2 * 2  # two passable edges, both directions
    costs = sorted(d["paper_cost"] for _, _, d in g.edges(data=True) if d["kind"] == "A")
    top_cost = 2 * (0.5 - V_TOP) / 0.1
    bottom_cost = 2 * (0.5 - V_BOTTOM) / 0.1
    assert costs == pytest.approx([top_cost, top_cost, bottom_cost, bottom_cost], abs=1e-6)
    # Each Type A edge leaves the cell just below its saddle speed.
    for (n, level), _, d in g.edges(data=True):
        if d["kind"] == "A":
            assert vc.cells[n][level].speed_high_mps == pytest.approx(vc.edge_speed_mps[d["edge"]])


def test_paper_route_takes_the_wide_passage_and_shortest_the_narrow_one() -> None:
    ws, rm = two_passages()
    routes = plan_routes(ws, START, GOAL, roadmap=rm)
    assert routes.paper.narrowest_clearance_m == pytest.approx(0.5 - 0.17, abs=1e-3)
    assert routes.shortest.narrowest_clearance_m == pytest.approx(0.3 - 0.17, abs=1e-6)
    assert routes.shortest.length_m < routes.paper.length_m
    assert max(y for _, y in routes.paper.polyline) > 3.0
    assert routes.shortest.narrowest_point == pytest.approx((3.0, 0.3), abs=1e-6)


def check_route(ws: Workspace, route, start: Pose, goal: Pose) -> None:
    poly = route.polyline
    assert route.nodes[0] == pytest.approx((start.x_m, start.y_m))
    assert route.nodes[-1] == pytest.approx((goal.x_m, goal.y_m))
    np.testing.assert_allclose(poly[0], [start.x_m, start.y_m])
    np.testing.assert_allclose(poly[-1], [goal.x_m, goal.y_m])
    steps = np.hypot(*np.diff(poly, axis=0).T)
    assert np.all(steps > 0), "no duplicate consecutive points"
    assert route.length_m == pytest.approx(steps.sum())
    np.testing.assert_allclose(route.clearance, ws.clearance(poly), atol=1e-9)
    assert route.narrowest_clearance_m == pytest.approx(route.clearance.min())
    assert route.narrowest_clearance_m > 0
    for a, b in zip(poly[:-1], poly[1:], strict=True):
        assert ws.segment_clearance(a, b) >= -1e-3  # every chord is safe for the robot's disc
    for node in route.nodes:  # the route passes through each of its nodes, in order
        assert np.min(np.hypot(*(poly - node).T)) < 1e-9
    assert len(set(route.node_ids)) == len(route.node_ids), "routes are simple"


def test_candidates_are_distinct_simple_routes_including_paper_and_shortest() -> None:
    ws, rm = two_passages()
    connected = connect_endpoints(rm, ws, START, GOAL)
    vc = build_vcgraph(connected, ws)
    paper, shortest = search_paper(vc), shortest_route(vc)
    candidates = candidate_routes(vc, k=5)
    keys = [r.edges for r in candidates]
    assert len(keys) == len(set(keys)) == 2  # the room has exactly two simple routes
    assert paper.edges in keys and shortest.edges in keys
    estimates = [r.time_estimate_s for r in candidates]
    assert estimates == sorted(estimates)
    for r in candidates:
        check_route(ws, r, START, GOAL)
        assert r.paper_cost is not None and r.paper_cost > 0
    assert paper.paper_cost == min(r.paper_cost for r in candidates)


def test_many_candidates_in_a_block_grid() -> None:
    world = World(box(0, 0, 8, 8), tuple(box(1 + 2 * i, 1 + 2 * j, 2.2 + 2 * i, 2.2 + 2 * j)
                                         for i in range(3) for j in range(3)))
    ws = Workspace(world, ROBOT)
    start, goal = Pose(0.5, 0.5), Pose(7.5, 7.5)
    routes = plan_routes(ws, start, goal, k=12)
    assert 12 <= len(routes.candidates) <= 14
    assert len({r.edges for r in routes.candidates}) == len(routes.candidates)
    shortest_length = routes.shortest.length_m
    assert all(r.length_m >= shortest_length - 1e-9 for r in routes.candidates)
    for r in routes.candidates:
        check_route(ws, r, start, goal)
    # The paper route is optimal for the paper cost over G^v: check against networkx on the same graph.
    vc = routes.vcgraph
    best = nx.dijkstra_path_length(vc.graph, (vc.connected.start_node, 0), (vc.connected.goal_node, 0))
    assert routes.paper.paper_cost == pytest.approx(best, abs=1e-3)


def test_start_on_an_edge_splits_it_and_connectors_are_free() -> None:
    ws, rm = two_passages()
    edge = max(rm.edges, key=lambda e: len(e.points))
    x, y = edge.points[len(edge.points) // 2]
    start = Pose(float(x), float(y))  # exactly on an edge's polyline: the edge is split there
    goal = Pose(4.0, 3.5)  # off the roadmap: joined by a straight connector
    con = connect_endpoints(rm, ws, start, goal)
    assert np.allclose(con.roadmap.nodes[con.start_node], [x, y])
    assert len(con.connector_edges) == 1
    connector = con.roadmap.edges[con.connector_edges[0]]
    assert ws.is_free_segment(connector.points[0], connector.points[-1])
    assert len(con.roadmap.edges) == len(rm.edges) + 1 + 1 + 1  # start split, goal split, connector
    route = search_paper(build_vcgraph(con, ws))
    check_route(ws, route, start, goal)


def test_goal_behind_too_narrow_gap_names_the_gap() -> None:
    # The only way to the right room is a 0.30 m gap at the bottom: narrower than the 0.34 m robot.
    world = World(box(0, 0, 6, 4), (box(2.9, 0.3, 3.1, 4.0),))
    ws = Workspace(world, ROBOT)
    with pytest.raises(PlanningError) as info:
        plan_routes(ws, START, Pose(5.0, 2.0))
    message = str(info.value)
    assert "\n" not in message
    assert "(3.000, 0.150)" in message
    assert "0.300 m wide" in message and "needs 0.340 m" in message


def test_goal_in_a_separate_room_is_reported() -> None:
    world = World(box(0, 0, 6, 4), (box(2.9, 0.0, 3.1, 4.0),))
    ws = Workspace(world, ROBOT)
    with pytest.raises(PlanningError, match="separate them completely"):
        plan_routes(ws, START, Pose(5.0, 2.0))


def test_lone_node_room_routes_through_its_centre() -> None:
    ws = Workspace(World(box(0, 0, 3, 3)), ROBOT)
    start, goal = Pose(0.5, 0.5), Pose(2.5, 2.5)
    routes = plan_routes(ws, start, goal)
    check_route(ws, routes.paper, start, goal)
    assert routes.paper.nodes[1] == pytest.approx((1.5, 1.5))


def test_arc_index_is_cell_arcs_mapped_to_vertex_positions() -> None:
    # build_vcgraph records the arcs as vertex indices for the search (issue 17); mapped back through
    # cell_vertices they must be cell_arcs exactly, in order, with the same weights.
    ws, rm = two_passages()
    vc = build_vcgraph(connect_endpoints(rm, ws, START, GOAL), ws)
    assert vc.arc_index is not None
    src, dst, weight, first = vc.arc_index
    cells = [c for c, _ in vc.cell_vertices]
    mapped = [(cells[a], cells[b]) for a, b in zip(src, dst, strict=True)]
    assert mapped == [(a, b) for a, b, _, _ in vc.cell_arcs]
    assert weight == [d["weight"] for _, _, _, d in vc.cell_arcs]
    assert [cells[i] for i in first] == [(n, 0) for n in range(len(vc.cells))]
    assert any(d["kind"] == "B" for _, _, _, d in vc.cell_arcs)  # the stacks have more than one cell here


@pytest.mark.parametrize(("n", "batch"), [(0, 4), (1, 4), (50, 3), (400, 256), (3000, 16)])
def test_nearest_first_is_the_full_order_batch_by_batch(n: int, batch: int) -> None:
    """Every index not skipped, by (distance, index), as one lexsort gives them (ties included)."""
    from create_vc.planner.vcgraph import _nearest_first

    rng = np.random.default_rng(n)
    dist = np.round(rng.uniform(0.0, 5.0, n), 1)  # many ties
    skip = rng.choice(n, size=min(n, 10), replace=False) if n else np.zeros(0, dtype=np.intp)
    skipped = set(skip.tolist())
    want = [j for j in np.lexsort((np.arange(n), dist)).tolist() if j not in skipped]
    assert list(_nearest_first(dist, skip, batch)) == want


@pytest.mark.parametrize("seed", range(6))
def test_dijkstra_stopping_at_the_target_gives_the_full_trees_path(seed: int) -> None:
    """dijkstra_tree(..., target): the target's distance and its predecessor chain as the full tree's."""
    from create_vc.planner.vcgraph import dijkstra_tree

    rng = np.random.default_rng(seed)
    n, m = 60, 200
    src, dst = rng.integers(0, n, m), rng.integers(0, n, m)
    weight = np.round(rng.uniform(0.0, 3.0, m), 1)  # ties and zero weights
    for target in range(1, n, 7):
        full_d, full_p = dijkstra_tree(n, src, dst, weight, 0)
        d, p = dijkstra_tree(n, src, dst, weight, 0, target)
        assert d[target] == full_d[target]
        node = target
        while np.isfinite(full_d[target]) and node != 0:
            assert p[node] == full_p[node]
            node = int(full_p[node])
