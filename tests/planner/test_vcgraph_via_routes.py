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


def _via_edge_reference(vc, k: int) -> list[tuple[int, ...]]:
    """The via-edge method written plainly: every via edge's route built in full, deduplicated by edges."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    rm, con = vc.roadmap, vc.connected
    s, t = con.start_node, con.goal_node
    idx = np.array([i for i, e in enumerate(rm.edges) if e.saddle_clearance_m > 0.0])
    w = np.maximum(vcgraph._edge_time_estimates([rm.edges[i] for i in idx], vc.workspace), 1e-12)
    u = np.array([rm.edges[i].u for i in idx])
    v = np.array([rm.edges[i].v for i in idx])
    best: dict[tuple[int, int], int] = {}
    for j in np.lexsort((w, np.maximum(u, v), np.minimum(u, v)))[::-1]:  # cheapest parallel edge wins
        if u[j] != v[j]:
            best[(min(u[j], v[j]), max(u[j], v[j]))] = j
    tree = np.array(sorted(best.values()))
    n = len(rm.nodes)
    rows, cols = np.concatenate((u[tree], v[tree])), np.concatenate((v[tree], u[tree]))
    mat = csr_matrix((np.concatenate((w[tree], w[tree])), (rows, cols)), shape=(n, n))
    dist, pred = dijkstra(mat, directed=True, indices=[s, t], return_predecessors=True)
    forward, backward = dist[0][u] + w + dist[1][v], dist[0][v] + w + dist[1][u]
    cost = np.minimum(forward, backward)
    routes: list[tuple[int, ...]] = []
    for j in np.argsort(cost, kind="stable")[: 200 * k]:
        if len(routes) >= k:
            break
        a, b = (u[j], v[j]) if forward[j] <= backward[j] else (v[j], u[j])
        path = [int(a)]
        while path[-1] != s:
            path.append(int(pred[0][path[-1]]))
        nodes = path[::-1] + [int(b)]
        while nodes[-1] != t:
            nodes.append(int(pred[1][nodes[-1]]))
        if len(set(nodes)) != len(nodes):
            continue
        via = len(path) - 1
        key = tuple(int(idx[j]) if m == via else int(idx[best[(min(x, y), max(x, y))]])
                    for m, (x, y) in enumerate(zip(nodes[:-1], nodes[1:], strict=True)))
        if key not in routes:
            routes.append(key)
    return routes


def test_via_edge_routes_equal_the_plain_method_on_a_long_hall() -> None:
    from tools.bench_plan import hall_mission

    mission = hall_mission(1200, 3)
    ws = Workspace.from_mission(mission)
    vc = _vc(ws, mission.start, mission.goal)
    for k in (1, 3, 6):
        assert [r.edges for r in via_edge_routes(vc, k)] == _via_edge_reference(vc, k)
