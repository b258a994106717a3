"""Via-edge candidate routes (large roadmaps) and the scipy searches behind search_paper / shortest_route."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from test_vcgraph_search import GOAL, START, check_route, two_passages

from create_vc.mission import Mission, Pose, World
from create_vc.planner import plan_mission, vcgraph
from create_vc.planner.vcgraph import (
    build_vcgraph,
    candidate_routes,
    connect_endpoints,
    search_paper,
    shortest_route,
    via_edge_routes,
)
from create_vc.planner.workspace import Workspace
from create_vc.safety import SafetyModel
from tests.support.worlds import ROBOT, box


def block_grid(n: int) -> tuple[Workspace, Pose, Pose]:
    """n × n boxes of 0.6 m on a 1.2 m pitch: gaps of 0.6 m, wider than the robot (0.34 m)."""
    size = 1.2 * n + 0.6
    world = World(box(0, 0, size, size), tuple(
        box(0.6 + 1.2 * i, 0.6 + 1.2 * j, 1.2 + 1.2 * i, 1.2 + 1.2 * j) for i in range(n) for j in range(n)))
    return Workspace(world, ROBOT), Pose(0.3, 0.3), Pose(size - 0.3, size - 0.3)


def _vc(ws: Workspace, start: Pose, goal: Pose):
    from create_vc.planner.roadmap import build_roadmap

    return build_vcgraph(connect_endpoints(build_roadmap(ws), ws, start, goal), ws)


def test_via_edge_routes_of_two_passages_are_its_two_routes() -> None:
    ws, rm = two_passages()
    vc = build_vcgraph(connect_endpoints(rm, ws, START, GOAL), ws)
    routes = via_edge_routes(vc, k=5)
    assert len(routes) == 2  # the room has exactly two simple routes
    assert {r.edges for r in routes} == {search_paper(vc).edges, shortest_route(vc).edges}
    assert routes[0].time_estimate_s <= routes[1].time_estimate_s
    for r in routes:
        check_route(ws, r, START, GOAL)


def test_via_edge_routes_start_with_the_fastest_estimate_and_are_distinct() -> None:
    ws, start, goal = block_grid(5)
    vc = _vc(ws, start, goal)
    routes = via_edge_routes(vc, k=8)
    assert len(routes) == 8
    assert len({r.edges for r in routes}) == 8
    for r in routes:
        check_route(ws, r, start, goal)
    # The first is the least-estimate route: compare with networkx on the same edge weights.
    g = nx.Graph()
    for e in vc.roadmap.edges:
        if e.saddle_clearance_m > 0:
            w = vcgraph._edge_time_estimate(e, ws)
            if not g.has_edge(e.u, e.v) or g[e.u][e.v]["weight"] > w:
                g.add_edge(e.u, e.v, weight=w)
    best = nx.dijkstra_path_length(g, vc.connected.start_node, vc.connected.goal_node)
    assert sum(vcgraph._edge_time_estimate(vc.roadmap.edges[i], ws) for i in routes[0].edges) == \
        pytest.approx(best, rel=1e-12)
    estimates = [r.time_estimate_s for r in routes]
    assert estimates[0] == pytest.approx(min(estimates), rel=1e-9)


def test_edge_time_estimates_match_the_per_edge_formula() -> None:
    ws, start, goal = block_grid(3)
    vc = _vc(ws, start, goal)
    edges = vc.roadmap.edges
    bulk = vcgraph._edge_time_estimates(edges, ws)
    single = np.array([vcgraph._edge_time_estimate(e, ws) for e in edges])
    np.testing.assert_allclose(bulk, single, rtol=1e-12)


def test_scipy_searches_agree_with_networkx() -> None:
    ws, start, goal = block_grid(4)
    vc = _vc(ws, start, goal)
    con = vc.connected
    paper = search_paper(vc)
    best = nx.dijkstra_path_length(vc.graph, (con.start_node, 0), (con.goal_node, 0), weight="weight")
    tie = vcgraph._TIE_BREAK_S_PER_M
    assert paper.paper_cost + tie * paper.length_m == pytest.approx(best, abs=1e-9)
    g = nx.Graph()
    for e in vc.roadmap.edges:
        if e.saddle_clearance_m > 0 and (not g.has_edge(e.u, e.v) or g[e.u][e.v]["length"] > e.length_m):
            g.add_edge(e.u, e.v, length=e.length_m)
    shortest = shortest_route(vc)
    assert shortest.length_m == pytest.approx(
        nx.dijkstra_path_length(g, con.start_node, con.goal_node, weight="length"), abs=1e-9)


def test_large_roadmap_uses_via_edges_and_exact_is_not_slower_than_paper() -> None:
    ws, start, goal = block_grid(11)
    vc = _vc(ws, start, goal)
    assert sum(1 for e in vc.roadmap.edges if e.saddle_clearance_m > 0) > vcgraph.YEN_MAX_EDGES
    cands = candidate_routes(vc, k=4)
    keys = [r.edges for r in cands]
    assert len(set(keys)) == len(keys) >= 4
    assert search_paper(vc).edges in keys and shortest_route(vc).edges in keys
    mission = Mission(robot=ROBOT, world=ws.world, start=start, goal=goal, name="grid", source="<grid>")
    # The 25 m grid routes need 0.13 m localization accuracy at their end; the robot's default m(s) of 1 %
    # leaves no room, so this search test plans both costs under the paper's model (perfect localization).
    paper_model = SafetyModel.paper(ROBOT)
    exact = plan_mission(mission, "exact", safety=paper_model)
    paper = plan_mission(mission, "paper", safety=paper_model)
    assert exact.certificate.ok and paper.certificate.ok
    assert exact.trajectory.travel_time_s <= paper.trajectory.travel_time_s + 1e-9
    assert exact.shortest is not None
    assert exact.trajectory.travel_time_s <= exact.shortest.travel_time_s + 1e-9
