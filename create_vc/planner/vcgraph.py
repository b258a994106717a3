"""The vc-method's graph: critical points, cells, the adjacency graph G^v, and route search (paper §4-§5).

What P2 (trajectory/planner) should call::

    routes = plan_routes(workspace, mission.start, mission.goal, k=20)
    routes.paper        # Route chosen by the paper's §5.1 Type A cost over G^v (``--cost paper``)
    routes.shortest     # geometrically shortest Route on the roadmap
    routes.candidates   # up to k distinct simple Routes (always incl. paper and shortest), ordered by a
                        # travel-time estimate; re-rank them by the realized profile time (``--cost exact``)

Searches run on a binary-heap Dijkstra over plain arrays; the networkx G^v (``VcGraph.graph``)
is built on first use. Candidates come from Yen's k-shortest simple paths on roadmaps of up to
YEN_MAX_EDGES passable edges, and from the via-edge method (``via_edge_routes``) beyond.

It raises PlanningError when the goal cannot be reached at any speed, naming the narrowest gap.

Model (docs/design.md §4):
- Type I critical point of a roadmap edge: its clearance minimum (the saddle), speed v_e = v_lim there.
- Type II critical point at a roadmap node: speed v_n = v_lim at the node (a local maximum of the
  height function where three vc-obstacles meet). Start and goal are stacks with v_n = 0: the robot
  starts and ends at rest.
- The stack of cells above a node n: the speed intervals [0, s1], [s1, s2], ..., [s_k, v_n] between the
  distinct saddle speeds s_i < v_n of its incident passable edges.
- G^v (networkx MultiDiGraph): a vertex (n, level) per cell; zero-weight Type B edges between
  consecutive cells of a stack; for each passable roadmap edge (saddle clearance > 0) a Type A edge in
  each direction between the cells just below its saddle speed on both stacks (all lower cells of the
  stack also border its vertical partition; they are reached through the free Type B edges, so the
  choice does not change any search result). Weight of a Type A edge i→j (eq. of §5.1):
  (v_n(i) − v_ij)/|a_min| + (v_n(j) − v_ij)/a_max with v_ij = min(v_e, v_n(i), v_n(j)), plus a tie-break
  of 1e-6 s per metre so that routes of equal paper cost (e.g. all at max_speed) prefer the shorter.

Start and goal join the roadmap at the nearest polyline point (a node, or a point that splits an edge)
that the robot's disc can reach along a straight segment; ConnectedRoadmap is that roadmap with the two
extra nodes, the connector edges and the split edges. No direct start-goal edge is added: routes follow
the roadmap, as in the paper.

Length: about 750 lines: the paper's §4-5 construction (critical points, cells, G^v, both route costs
and the candidate searches) reads as one argument, and the searches share G^v's private tables.
"""

from __future__ import annotations

import bisect
import heapq
import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # networkx costs 0.3-0.6 s to import: only where a graph is built
    import networkx as nx

from create_vc.errors import PlanningError
from create_vc.mission import Pose
from create_vc.planner.roadmap import Roadmap, RoadmapEdge, build_roadmap, paused_gc, saddle_index
from create_vc.planner.workspace import Workspace

FloatArray = NDArray[np.float64]

_TIE_BREAK_S_PER_M = 1e-6
_SAME_POINT_M = 1e-6
#: How much closer to the walls than its ends a start or goal connector may pass (m), and how many
#: free connectors that pass closer are looked past for one that doesn't (see _connect_one).
_CONNECTOR_DIP_M = 1e-3
_MAX_SQUEEZED_CONNECTORS = 256
_SPEED_FLOOR_MPS = 1e-3  # in time estimates, so an edge of (almost) zero speed costs a lot, not infinity


@dataclass(frozen=True)
class CriticalPoint:
    """A critical point of the height function: Type I (edge saddle) or Type II (node maximum)."""

    kind: Literal["I", "II"]
    x_m: float
    y_m: float
    clearance_m: float
    speed_mps: float
    edge: int | None = None  # roadmap edge index (Type I)
    node: int | None = None  # roadmap node index (Type II)


@dataclass(frozen=True)
class Cell:
    """One 3D cell of a stack: the speeds [speed_low_mps, speed_high_mps] above roadmap node ``node``."""

    node: int
    level: int  # 0 is the lowest cell of the stack
    speed_low_mps: float
    speed_high_mps: float

    @property
    def speed_mid_mps(self) -> float:
        """The G^v vertex's speed: the midpoint of the cell (paper §5)."""
        return 0.5 * (self.speed_low_mps + self.speed_high_mps)


@dataclass(frozen=True)
class ConnectedRoadmap:
    """A roadmap with the start and goal as nodes, joined by collision-free connector edges."""

    roadmap: Roadmap  # nodes and edges incl. start, goal, split points and connectors
    start_node: int
    goal_node: int
    connector_edges: tuple[int, ...]  # indices into roadmap.edges of the start/goal connectors
    base: Roadmap  # the roadmap before connecting


@dataclass(frozen=True)
class Route:
    """A route from start to goal along the roadmap, with its geometry and clearance profile."""

    nodes: tuple[tuple[float, float], ...]  # roadmap nodes visited incl. start and goal
    polyline: FloatArray  # (M, 2) the full path start→goal, no duplicate consecutive points
    clearance: FloatArray  # (M,) robot clearance at the polyline points
    length_m: float
    narrowest_clearance_m: float
    narrowest_point: tuple[float, float]
    paper_cost: float | None
    edges: tuple[int, ...] = ()  # indices into the connected roadmap's edges, in travel order
    node_ids: tuple[int, ...] = ()  # indices of ``nodes`` in the connected roadmap
    time_estimate_s: float = 0.0  # Σ ds / v_lim(s) along the polyline (ignores accelerations)


@dataclass(frozen=True)
class VcGraph:
    """Critical points, cells and the adjacency graph G^v of one (connected) roadmap."""

    connected: ConnectedRoadmap
    workspace: Workspace
    node_speed_mps: FloatArray  # v_n per roadmap node (0 at start and goal)
    edge_speed_mps: FloatArray  # v_e per roadmap edge (0 for edges the robot cannot pass)
    cells: dict[int, tuple[Cell, ...]]  # stack of cells per roadmap node
    # G^v as plain lists: vertices ((node, level), attributes) and arcs (a, b, key, attributes).
    cell_vertices: tuple[tuple[tuple[int, int], dict[str, object]], ...] = field(repr=False, compare=False)
    cell_arcs: tuple[tuple[tuple[int, int], tuple[int, int], object, dict[str, object]], ...] = field(
        repr=False, compare=False)
    # The same arcs as indices into cell_vertices (source, target) and weights, and each node's first
    # vertex index; build_vcgraph records them as it goes, so the search need not map the arcs again.
    arc_index: tuple[list[int], list[int], list[float], list[int]] | None = field(
        default=None, repr=False, compare=False)

    @property
    def roadmap(self) -> Roadmap:
        return self.connected.roadmap

    @cached_property
    def speed_lists(self) -> tuple[list[float], list[float]]:
        """``node_speed_mps`` and ``edge_speed_mps`` as Python floats (the same values), for loops that
        read them one at a time: a numpy scalar read costs ten times a list read (issue 17)."""
        return self.node_speed_mps.tolist(), self.edge_speed_mps.tolist()

    @cached_property
    def critical_points(self) -> tuple[CriticalPoint, ...]:
        """Type I points (each edge's saddle), then Type II points (each node but start and goal).

        Made on first use: the search does not read them, and 9,000 of them took 30 ms of the route
        search at 10,000 obstacle vertices (issue 17).
        """
        rm = self.connected.roadmap
        ends = (self.connected.start_node, self.connected.goal_node)
        edge_speed = self.edge_speed_mps.tolist()
        node_speed = self.node_speed_mps.tolist()
        critical: list[CriticalPoint] = []
        for i, e in enumerate(rm.edges):
            x, y = e.points[e.saddle_index].tolist()
            critical.append(CriticalPoint("I", x, y, e.saddle_clearance_m, edge_speed[i], edge=i))
        for n, ((x, y), clear) in enumerate(zip(rm.nodes.tolist(), rm.node_clearance.tolist(), strict=True)):
            if n not in ends:
                critical.append(CriticalPoint("II", x, y, clear, node_speed[n], node=n))
        return tuple(critical)

    @cached_property
    def graph(self) -> nx.MultiDiGraph:
        """G^v (networkx): vertices (node, level); arc attributes weight, kind, edge, forward, paper_cost.

        Built on first use: the search itself runs on the arc lists, and building the networkx graph
        took 0.3 s of the 2 s budget at 10,000 obstacle vertices.
        """
        import networkx as nx

        g = nx.MultiDiGraph()
        g.add_nodes_from(self.cell_vertices)
        g.add_edges_from(self.cell_arcs)
        return g


@dataclass(frozen=True)
class RouteSet:
    """Everything plan_routes computed: the roadmaps, G^v and the routes."""

    roadmap: Roadmap
    vcgraph: VcGraph
    paper: Route
    shortest: Route
    candidates: list[Route]

    @property
    def connected(self) -> ConnectedRoadmap:
        return self.vcgraph.connected


# ---- connecting start and goal ---------------------------------------------------------------------


def _make_edge(u: int, v: int, pts: FloatArray, workspace: Workspace, parabolic: bool,
               clearance: FloatArray | None = None) -> RoadmapEdge:
    c = workspace.clearance(pts) if clearance is None else clearance
    saddle = saddle_index(pts, c)
    length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    return RoadmapEdge(u, v, pts, c, length, saddle, float(c.min()), parabolic)


def _segment_points(a: FloatArray, b: FloatArray, max_chord: float) -> FloatArray:
    n = max(1, int(np.ceil(float(np.hypot(*(b - a))) / max_chord)))
    return a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a)


class _Builder:
    """Mutable node and edge lists while start and goal are being connected."""

    def __init__(self, roadmap: Roadmap) -> None:
        self.nodes = [np.asarray(p, dtype=float) for p in roadmap.nodes]
        self.node_clearance = list(map(float, roadmap.node_clearance))
        self.edges: list[RoadmapEdge] = list(roadmap.edges)

    def add_node(self, p: FloatArray, clearance: float) -> int:
        self.nodes.append(np.asarray(p, dtype=float))
        self.node_clearance.append(clearance)
        return len(self.nodes) - 1

    def attach_point(self, edge_index: int, point_index: int, workspace: Workspace) -> int:
        """The node at polyline point ``point_index`` of an edge, splitting the edge if needed."""
        e = self.edges[edge_index]
        if point_index == 0:
            return e.u
        if point_index == len(e.points) - 1:
            return e.v
        mid = self.add_node(e.points[point_index], float(e.clearance[point_index]))
        first = _make_edge(e.u, mid, e.points[: point_index + 1], workspace, e.parabolic,
                           e.clearance[: point_index + 1])
        second = _make_edge(mid, e.v, e.points[point_index:], workspace, e.parabolic,
                            e.clearance[point_index:])
        self.edges[edge_index] = first
        self.edges.append(second)
        return mid

    def roadmap(self, factor: int) -> Roadmap:
        nodes = np.array(self.nodes, dtype=float).reshape(-1, 2)
        return Roadmap(nodes, np.array(self.node_clearance, dtype=float), tuple(self.edges), factor)


def _connect_one(builder: _Builder, workspace: Workspace, pose: Pose, label: str, max_chord: float
                 ) -> tuple[int, int | None]:
    """Add ``pose`` as a node joined to the nearest visible roadmap point; return (node, connector edge)."""
    p = np.array([pose.x_m, pose.y_m], dtype=float)
    where = f"{label} ({pose.x_m:g}, {pose.y_m:g})"
    used = {v for e in builder.edges for v in (e.u, e.v)}
    lone = [n for n in range(len(builder.nodes)) if n not in used]
    counts = np.array([len(e.points) for e in builder.edges], dtype=np.intp)
    edge_of = np.concatenate((np.repeat(np.arange(len(counts)), counts), np.full(len(lone), -1)))
    first = np.concatenate(([0], np.cumsum(counts)[:-1])) if len(counts) else np.zeros(0, dtype=np.intp)
    index_in = np.concatenate((np.arange(int(counts.sum())) - np.repeat(first, counts), np.array(lone)))
    chunks = [e.points for e in builder.edges] + [builder.nodes[n][None, :] for n in lone]
    if not chunks:
        raise PlanningError(f"{where}: the free space around it has no roadmap (too small for the robot?)")
    points = np.concatenate(chunks).reshape(-1, 2)
    dist_all = np.hypot(points[:, 0] - p[0], points[:, 1] - p[1])
    # Nearest points first: a partial sort of the closest few, the full order only if all fail.
    near = min(64, len(points))
    head = np.argpartition(dist_all, near - 1)[:near] if near < len(points) else np.arange(len(points))
    head = head[np.lexsort((head, dist_all[head]))]
    rest = _nearest_first(dist_all, head)
    chosen: tuple[int, FloatArray, FloatArray] | None = None
    squeezed: tuple[int, FloatArray, FloatArray] | None = None  # the nearest free one, if all squeeze
    n_squeezed = 0
    for idx in itertools.chain(head.tolist(), rest):
        dist = float(dist_all[idx])
        target = points[idx]
        if dist > _SAME_POINT_M and not workspace.is_free_segment(p, target):
            continue
        if dist <= _SAME_POINT_M:
            edge_index, k = int(edge_of[idx]), int(index_in[idx])
            return (k if edge_index < 0 else builder.attach_point(edge_index, k, workspace)), None
        pts = _segment_points(p, target, max_chord)
        c = workspace.clearance(pts)
        # A connector that passes closer to the walls than both its ends are (skirting a corner on the
        # way to a roadmap point beyond it) can leave the robot no room for the localization margin
        # where a straight way out along the open side had plenty; so the nearest connector that stays
        # as clear as its ends is taken, and the nearest free one only if none of the next few does.
        if float(c.min()) >= min(float(c[0]), float(c[-1])) - _CONNECTOR_DIP_M:
            chosen = (idx, pts, c)
            break
        if squeezed is None:
            squeezed = (idx, pts, c)
        n_squeezed += 1
        if n_squeezed >= _MAX_SQUEEZED_CONNECTORS:
            break
    pick = chosen if chosen is not None else squeezed
    if pick is None:
        raise PlanningError(
            f"{where}: no roadmap point can be reached along a straight collision-free segment; "
            "move it into the open"
        )
    idx, pts, c = pick
    edge_index, k = int(edge_of[idx]), int(index_in[idx])
    anchor = k if edge_index < 0 else builder.attach_point(edge_index, k, workspace)
    node = builder.add_node(p, workspace.clearance_at(*p))
    builder.edges.append(_make_edge(node, anchor, pts, workspace, False, c))
    return node, len(builder.edges) - 1


def _nearest_first(dist: FloatArray, skip: NDArray[np.intp], first_batch: int = 256) -> Iterator[int]:
    """The indices of ``dist`` not in ``skip``, by (distance, index), sorted a batch at a time.

    The same order as one lexsort of them all, which at 10,000 obstacle vertices (200,000 roadmap
    points) costs 20 ms while the point found is usually among the next few hundred (issue 17). Each
    batch is every remaining index up to the k-th smallest remaining distance, ties included, so the
    batches are consecutive runs of the full order; k doubles from batch to batch.
    """
    left = np.ones(len(dist), dtype=bool)
    left[skip] = False
    k = first_batch
    while True:
        remaining = np.flatnonzero(left)
        if remaining.size == 0:
            return
        d = dist[remaining]
        if k < remaining.size:
            bound = np.partition(d, k - 1)[k - 1]
            take = remaining[d <= bound]
        else:
            take = remaining
        batch = take[np.lexsort((take, dist[take]))]
        left[batch] = False
        yield from batch.tolist()
        k *= 2


def connect_endpoints(roadmap: Roadmap, workspace: Workspace, start: Pose, goal: Pose,
                      max_chord_m: float = 0.02) -> ConnectedRoadmap:
    """Join start and goal to the roadmap by straight segments the robot's disc can sweep safely."""
    builder = _Builder(roadmap)
    start_node, start_edge = _connect_one(builder, workspace, start, "start", max_chord_m)
    goal_node, goal_edge = _connect_one(builder, workspace, goal, "goal", max_chord_m)
    connectors = tuple(e for e in (start_edge, goal_edge) if e is not None)
    joined = builder.roadmap(roadmap.scaling_factor)
    return ConnectedRoadmap(joined, start_node, goal_node, connectors, roadmap)


# ---- G^v -------------------------------------------------------------------------------------------


def _type_a_cost(v_i: float, v_j: float, v_e: float, decel: float, accel: float) -> float:
    """§5.1: decelerate from v_max(p_i) to the saddle speed, then accelerate to v_max(p_j)."""
    v_ij = min(v_e, v_i, v_j)
    return (v_i - v_ij) / decel + (v_j - v_ij) / accel


def build_vcgraph(roadmap: Roadmap | ConnectedRoadmap, workspace: Workspace) -> VcGraph:
    """Critical points, stacks of cells and G^v; start and goal stacks (if connected) are at rest."""
    if isinstance(roadmap, ConnectedRoadmap):
        connected = roadmap
    else:
        connected = ConnectedRoadmap(roadmap, -1, -1, (), roadmap)
    rm = connected.roadmap
    robot = workspace.robot
    node_speed = workspace.speed_limit_for_clearance(rm.node_clearance).astype(float)
    for n in (connected.start_node, connected.goal_node):
        if n >= 0:
            node_speed[n] = 0.0
    saddles = np.array([e.saddle_clearance_m for e in rm.edges], dtype=float)
    edge_speed = workspace.speed_limit_for_clearance(saddles).astype(float).reshape(-1)
    # Plain Python values throughout: this runs once per node and edge (20,000 at 10,000 vertices).
    edge_speed_list = edge_speed.tolist()
    node_speed_list = node_speed.tolist()
    node_pos = [tuple(p) for p in rm.nodes.tolist()]

    incident: list[list[int]] = [[] for _ in range(len(rm.nodes))]
    for i, e in enumerate(rm.edges):
        incident[e.u].append(i)
        if e.v != e.u:
            incident[e.v].append(i)
    cells: dict[int, tuple[Cell, ...]] = {}
    levels_of: list[list[float]] = []
    vertices: list[tuple[tuple[int, int], dict[str, object]]] = []
    arcs: list[tuple[tuple[int, int], tuple[int, int], object, dict[str, object]]] = []
    first_vertex: list[int] = []  # index in ``vertices`` of each node's lowest cell
    arc_src: list[int] = []
    arc_dst: list[int] = []
    arc_weight: list[float] = []
    for n in range(len(rm.nodes)):
        vn = node_speed_list[n]
        bounds = sorted({edge_speed_list[i] for i in incident[n] if 0.0 < edge_speed_list[i] < vn})
        levels = [0.0, *bounds, vn]
        levels_of.append(levels)
        pos = node_pos[n]
        base = len(vertices)
        first_vertex.append(base)
        if not bounds:  # one cell (most nodes): no generator, no pairwise
            c = Cell(n, 0, 0.0, vn)
            cells[n] = (c,)
            vertices.append(((n, 0), {"cell": c, "pos": pos, "speed": c.speed_mid_mps}))
            continue
        stack = tuple(Cell(n, k, lo, hi) for k, (lo, hi) in enumerate(itertools.pairwise(levels)))
        cells[n] = stack
        for c in stack:
            vertices.append(((n, c.level), {"cell": c, "pos": pos, "speed": c.speed_mid_mps}))
        for k in range(len(stack) - 1):
            arcs.append(((n, k), (n, k + 1), 0, {"kind": "B", "weight": 0.0, "edge": None}))
            arcs.append(((n, k + 1), (n, k), 0, {"kind": "B", "weight": 0.0, "edge": None}))
            arc_src += (base + k, base + k + 1)
            arc_dst += (base + k + 1, base + k)
            arc_weight += (0.0, 0.0)

    def cell_below(n: int, speed: float) -> int:
        """The level of the cell with speed_low < speed ≤ speed_high (levels rise strictly), else 0."""
        levels = levels_of[n]
        k = bisect.bisect_left(levels, speed)
        return k - 1 if 1 <= k < len(levels) and levels[k - 1] < speed else 0

    decel, accel = robot.decel_mps2, robot.accel_mps2
    for i, e in enumerate(rm.edges):
        ve = edge_speed_list[i]
        if ve <= 0.0 or e.saddle_clearance_m <= 0.0:
            continue  # too narrow for the robot: no vertical partition above the floor
        # Both directions at once: _type_a_cost's arithmetic inline (the same operations), each end's
        # cell found once.
        u, v = e.u, e.v
        vu, vv = node_speed_list[u], node_speed_list[v]
        low = min(ve, vu, vv)
        cell_u, cell_v = (u, cell_below(u, min(ve, vu))), (v, cell_below(v, min(ve, vv)))
        tie = _TIE_BREAK_S_PER_M * e.length_m
        cost = (vu - low) / decel + (vv - low) / accel
        w_forward = cost + tie
        arcs.append((cell_u, cell_v, (i, True),
                     {"kind": "A", "edge": i, "forward": True, "paper_cost": cost, "weight": w_forward}))
        cost = (vv - low) / decel + (vu - low) / accel
        arcs.append((cell_v, cell_u, (i, False),
                     {"kind": "A", "edge": i, "forward": False, "paper_cost": cost, "weight": cost + tie}))
        iu, iv = first_vertex[u] + cell_u[1], first_vertex[v] + cell_v[1]
        arc_src += (iu, iv)
        arc_dst += (iv, iu)
        arc_weight += (w_forward, cost + tie)
    return VcGraph(connected, workspace, node_speed, edge_speed, cells, tuple(vertices), tuple(arcs),
                   (arc_src, arc_dst, arc_weight, first_vertex))


# ---- routes ----------------------------------------------------------------------------------------


def _edge_time_estimate(e: RoadmapEdge, workspace: Workspace) -> float:
    v = np.maximum(workspace.speed_limit_for_clearance(e.clearance), _SPEED_FLOOR_MPS)
    seg = np.hypot(*np.diff(e.points, axis=0).T)
    return float(np.sum(seg * 0.5 * (1.0 / v[:-1] + 1.0 / v[1:])))


def _edge_time_estimates(edges: tuple[RoadmapEdge, ...] | list[RoadmapEdge], workspace: Workspace
                         ) -> FloatArray:
    """``_edge_time_estimate`` of every edge at once (one pass over the concatenated polylines)."""
    if not edges:
        return np.zeros(0)
    counts = np.array([len(e.points) for e in edges])
    pts = np.concatenate([e.points for e in edges])
    v = np.maximum(workspace.speed_limit_for_clearance(np.concatenate([e.clearance for e in edges])),
                   _SPEED_FLOOR_MPS)
    piece = np.hypot(*np.diff(pts, axis=0).T) * 0.5 * (1.0 / v[:-1] + 1.0 / v[1:])
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    piece = np.append(piece, 0.0)
    piece[starts[1:] - 1] = 0.0  # the step from one edge's last point to the next edge's first
    piece[-1] = 0.0
    return np.add.reduceat(piece, starts)


def _route_from_edges(vc: VcGraph, node_ids: list[int], edge_ids: list[int]) -> Route:
    rm = vc.roadmap
    pieces: list[FloatArray] = []
    clearances: list[FloatArray] = []
    paper = 0.0
    robot = vc.workspace.robot
    decel, accel = robot.decel_mps2, robot.accel_mps2
    node_speed, edge_speed = vc.speed_lists
    for a, b, i in zip(node_ids[:-1], node_ids[1:], edge_ids, strict=True):
        e = rm.edges[i]
        forward = e.u == a
        pts = e.points if forward else e.points[::-1]
        c = e.clearance if forward else e.clearance[::-1]
        skip = 1 if pieces else 0
        pieces.append(pts[skip:])
        clearances.append(c[skip:])
        paper += _type_a_cost(node_speed[a], node_speed[b], edge_speed[i], decel, accel)
    if pieces:
        polyline = np.concatenate(pieces)
        clearance = np.concatenate(clearances)
    else:  # start and goal are the same roadmap node
        polyline = rm.nodes[node_ids[:1]].copy()
        clearance = rm.node_clearance[node_ids[:1]].copy()
    keep = np.concatenate([[True], np.hypot(*np.diff(polyline, axis=0).T) > 1e-12])
    polyline, clearance = polyline[keep], clearance[keep]
    narrow = saddle_index(polyline, clearance)
    length = float(np.sum(np.hypot(*np.diff(polyline, axis=0).T)))
    v = np.maximum(vc.workspace.speed_limit_for_clearance(clearance), _SPEED_FLOOR_MPS)
    seg = np.hypot(*np.diff(polyline, axis=0).T)
    estimate = float(np.sum(seg * 0.5 * (1.0 / v[:-1] + 1.0 / v[1:])))
    return Route(
        nodes=tuple((float(rm.nodes[n][0]), float(rm.nodes[n][1])) for n in node_ids),
        polyline=polyline,
        clearance=clearance,
        length_m=length,
        narrowest_clearance_m=float(clearance.min()),
        narrowest_point=(float(polyline[narrow][0]), float(polyline[narrow][1])),
        paper_cost=paper,
        edges=tuple(edge_ids),
        node_ids=tuple(node_ids),
        time_estimate_s=estimate,
    )


def _passable(e: RoadmapEdge) -> bool:
    return e.saddle_clearance_m > 0.0


def _raise_unreachable(vc: VcGraph) -> None:
    """Explain why no passable route exists: separate rooms, or the narrowest gap on the widest route."""
    import networkx as nx

    con = vc.connected
    rm = con.roadmap
    s, t = con.start_node, con.goal_node
    g = nx.Graph()
    g.add_nodes_from(range(len(rm.nodes)))
    for i, e in enumerate(rm.edges):  # keep the widest of parallel edges
        if not g.has_edge(e.u, e.v) or g[e.u][e.v]["clearance"] < e.saddle_clearance_m:
            g.add_edge(e.u, e.v, clearance=e.saddle_clearance_m, index=i)
    sx, sy = rm.nodes[s]
    gx, gy = rm.nodes[t]
    ends = f"goal ({gx:g}, {gy:g}) cannot be reached from start ({sx:g}, {sy:g})"
    if not nx.has_path(g, s, t):
        raise PlanningError(f"{ends}: walls or obstacles separate them completely")
    tree = nx.maximum_spanning_tree(g, weight="clearance")
    path = nx.shortest_path(tree, s, t)
    worst = min(zip(path[:-1], path[1:], strict=True), key=lambda ab: tree[ab[0]][ab[1]]["clearance"])
    e = rm.edges[tree[worst[0]][worst[1]]["index"]]
    x, y = e.saddle_point
    ws = vc.workspace
    width = 2.0 * (e.saddle_clearance_m + ws.inflation_m)
    need = 2.0 * ws.inflation_m
    margin = ""
    if ws.robot.safety_margin_m:
        margin = f" (diameter {2 * ws.robot.radius_m:.3f} m + 2 × safety margin)"
    raise PlanningError(
        f"{ends} at any speed: the widest way through has a gap at ({x:.3f}, {y:.3f}) only {width:.3f} m "
        f"wide, and the robot needs {need:.3f} m{margin}"
    )


def _require_connected(vc: VcGraph) -> ConnectedRoadmap:
    con = vc.connected
    if con.start_node < 0 or con.goal_node < 0:
        raise ValueError("this VcGraph has no start and goal: build it from connect_endpoints(...)")
    return con


def dijkstra_tree(n: int, src: NDArray[np.intp], dst: NDArray[np.intp], weight: FloatArray, source: int,
                  target: int | None = None) -> tuple[FloatArray, NDArray[np.intp]]:
    """Least-weight distances from ``source`` over directed arcs src → dst, and each node's predecessor
    (-9999 where none, as scipy.sparse.csgraph.dijkstra). With ``target``, the search stops once the
    target is settled: its distance and the predecessors along its path are then final (the path's
    nodes were all settled before it), the other nodes' values may not be.

    A binary-heap Dijkstra over plain lists: scipy's costs 0.45 s to import on the command line, more
    than the searches themselves on a 10,000-vertex world (20 ms for 14,000 nodes here; issue 17). As
    scipy's, a node's distance is only replaced by a strictly smaller one, parallel arcs keep their
    cheapest weight, and zero weights count as 1e-15 (scipy's sparse matrix dropped explicit zeros).
    """
    order = np.lexsort((weight, dst, src))
    first = np.ones(order.size, dtype=bool)
    first[1:] = (src[order][1:] != src[order][:-1]) | (dst[order][1:] != dst[order][:-1])
    keep = order[first]  # sorted by src, then dst: each node's arcs are one run
    bounds = np.searchsorted(src[keep], np.arange(n + 1)).tolist()
    heads = dst[keep].tolist()
    costs = np.maximum(weight[keep], 1e-15).tolist()
    dist = [math.inf] * n
    pred = [-9999] * n
    done = [False] * n
    dist[source] = 0.0
    heap = [(0.0, source)]
    pop, push = heapq.heappop, heapq.heappush
    while heap:
        d, a = pop(heap)
        if done[a]:
            continue
        done[a] = True
        if a == target:
            break
        for k in range(bounds[a], bounds[a + 1]):
            b = heads[k]
            nd = d + costs[k]
            if nd < dist[b]:
                dist[b] = nd
                pred[b] = a
                push(heap, (nd, b))
    return np.array(dist), np.array(pred, dtype=np.intp)


def _sparse_dijkstra_path(n: int, src: NDArray[np.intp], dst: NDArray[np.intp], weight: FloatArray,
                          source: int, target: int) -> list[int] | None:
    """Least-weight directed path source → target (node indices), ``dijkstra_tree``; None if none."""
    dist, pred = dijkstra_tree(n, src, dst, weight, source, target)
    if not np.isfinite(dist[target]):
        return None
    path = [target]
    while path[-1] != source:
        path.append(int(pred[path[-1]]))
    return path[::-1]


def _dijkstra_cells(vc: VcGraph, source: tuple[int, int], target: tuple[int, int]
                    ) -> list[tuple[int, int]] | None:
    """nx.dijkstra_path(vc.graph, source, target, weight="weight"), on the arc lists (dijkstra_tree)."""
    nodes = [c for c, _ in vc.cell_vertices]
    if vc.arc_index is not None:  # recorded by build_vcgraph: vertex k of node n is first[n] + k
        arc_src, arc_dst, arc_weight, first = vc.arc_index

        def position(cell: tuple[int, int]) -> int | None:
            n, k = cell
            return first[n] + k if n in vc.cells and 0 <= k < len(vc.cells[n]) else None

        i_source, i_target = position(source), position(target)
        if i_source is None or i_target is None:
            return None
        if not vc.cell_arcs:
            return [source] if source == target else None
        src = np.array(arc_src, dtype=np.intp)
        dst = np.array(arc_dst, dtype=np.intp)
        weight = np.array(arc_weight, dtype=float)
    else:
        index = {c: i for i, c in enumerate(nodes)}
        if source not in index or target not in index:
            return None
        if not vc.cell_arcs:
            return [source] if source == target else None
        i_source, i_target = index[source], index[target]
        src = np.array([index[a] for a, _, _, _ in vc.cell_arcs], dtype=np.intp)
        dst = np.array([index[b] for _, b, _, _ in vc.cell_arcs], dtype=np.intp)
        weight = np.array([float(d["weight"]) for _, _, _, d in vc.cell_arcs])  # type: ignore[arg-type]
    found = _sparse_dijkstra_path(len(nodes), src, dst, weight, i_source, i_target)
    return None if found is None else [nodes[i] for i in found]


def search_paper(vc: VcGraph) -> Route:
    """The route of least §5.1 cost over G^v from the start cell to the goal cell."""
    con = _require_connected(vc)
    source, target = (con.start_node, 0), (con.goal_node, 0)
    if con.start_node == con.goal_node:
        return _route_from_edges(vc, [con.start_node], [])
    path = _dijkstra_cells(vc, source, target)
    if path is None:
        _raise_unreachable(vc)
        raise AssertionError  # unreachable: _raise_unreachable always raises
    steps = {(a, b) for a, b in zip(path[:-1], path[1:], strict=True) if a[0] != b[0]}
    best: dict[tuple[tuple[int, int], tuple[int, int]], tuple[float, int]] = {}
    for a, b, _, d in vc.cell_arcs:  # the cheapest of parallel Type A arcs (first one on a tie)
        if (a, b) not in steps:  # (most arcs: tested first, their weights never read)
            continue
        w = float(d["weight"])  # type: ignore[arg-type]
        if (a, b) not in best or w < best[(a, b)][0]:
            best[(a, b)] = (w, int(d["edge"]))  # type: ignore[call-overload]
    node_ids = [path[0][0]]
    edge_ids: list[int] = []
    for a, b in zip(path[:-1], path[1:], strict=True):
        if a[0] == b[0]:
            continue  # Type B: change speed in place
        edge_ids.append(best[(a, b)][1])
        node_ids.append(b[0])
    return _route_from_edges(vc, node_ids, edge_ids)


def shortest_route(vc: VcGraph) -> Route:
    """The geometrically shortest route on the roadmap among edges the robot can pass."""
    con = _require_connected(vc)
    rm = vc.roadmap
    passable = [(i, e.u, e.v, e.length_m) for i, e in enumerate(rm.edges) if _passable(e)]
    il, ul, vl, lengths = ([row[k] for row in passable] for k in range(4))
    idx = np.array(il, dtype=np.intp)
    u = np.array(ul, dtype=np.intp)
    v = np.array(vl, dtype=np.intp)
    length = np.array(lengths, dtype=float)
    nodes = None
    if con.start_node == con.goal_node:
        nodes = [con.start_node]
    elif idx.size:
        nodes = _sparse_dijkstra_path(len(rm.nodes), np.concatenate((u, v)), np.concatenate((v, u)),
                                      np.concatenate((length, length)), con.start_node, con.goal_node)
    if nodes is None:
        _raise_unreachable(vc)
        raise AssertionError  # unreachable: _raise_unreachable always raises
    best: dict[tuple[int, int], int] = {}
    for j in np.argsort(length, kind="stable")[::-1].tolist():  # the shortest parallel edge wins
        a, b = ul[j], vl[j]
        best[(a, b) if a < b else (b, a)] = il[j]
    edge_ids = [best[(min(a, b), max(a, b))] for a, b in zip(nodes[:-1], nodes[1:], strict=True)]
    return _route_from_edges(vc, nodes, edge_ids)


#: Roadmaps with more passable edges than this get their candidates from via-edge alternatives, not Yen.
YEN_MAX_EDGES = 200
#: Via-edge alternatives examined per requested route before giving up (bounds the search).
_VIA_EXAMINED_PER_ROUTE = 200


def via_edge_routes(vc: VcGraph, k: int) -> list[Route]:
    """Up to k distinct simple routes by the via-edge method, in increasing time estimate.

    Two Dijkstra trees (from the start and from the goal, dijkstra_tree, weights Σ ds/v_lim per
    edge) give, for every passable edge (a, b), the best route forced through it: the start tree's path
    to a, the edge, the goal tree's path from b. Those are sorted by cost and the first k distinct
    simple ones are kept. The first is the fastest-estimate route, as with Yen's k-shortest paths; the
    others are the best route through each alternative passage. Cost O(E log E) against Yen's
    O(k · route length · E log E): what keeps large roadmaps (10,000 obstacle vertices) fast.
    """
    con = _require_connected(vc)
    rm = vc.roadmap
    s, t = con.start_node, con.goal_node
    if s == t:
        return []
    passable = [(i, e) for i, e in enumerate(rm.edges) if _passable(e)]
    idx = np.array([i for i, _ in passable], dtype=np.intp)
    if idx.size == 0:
        return []
    w = np.maximum(_edge_time_estimates([e for _, e in passable], vc.workspace), 1e-12)
    u = np.array([e.u for _, e in passable], dtype=np.intp)
    v = np.array([e.v for _, e in passable], dtype=np.intp)
    lo, hi = np.minimum(u, v), np.maximum(u, v)
    order = np.lexsort((w, hi, lo))  # per node pair, the cheapest parallel edge first
    first = np.ones(order.size, dtype=bool)
    first[1:] = (lo[order][1:] != lo[order][:-1]) | (hi[order][1:] != hi[order][:-1])
    tree = order[first & (lo[order] != hi[order])]
    n = len(rm.nodes)
    arc_src = np.concatenate((lo[tree], hi[tree]))
    arc_dst = np.concatenate((hi[tree], lo[tree]))
    arc_w = np.concatenate((w[tree], w[tree]))
    ds, pred_from_s = dijkstra_tree(n, arc_src, arc_dst, arc_w, s)
    dt, pred_from_t = dijkstra_tree(n, arc_src, arc_dst, arc_w, t)
    pairs = zip(lo[tree].tolist(), hi[tree].tolist(), strict=True)
    pair_edge = dict(zip(pairs, idx[tree].tolist(), strict=True))
    forward = ds[u] + w + dt[v]
    backward = ds[v] + w + dt[u]
    cost = np.minimum(forward, backward)
    a_end = np.where(forward <= backward, u, v)
    b_end = np.where(forward <= backward, v, u)

    pred_s, pred_t = pred_from_s.tolist(), pred_from_t.tolist()  # Python lists: fast pointer chasing

    def tree_paths(a: int, b: int) -> tuple[list[int], list[int]] | None:
        """The start tree's path a → s and the goal tree's path b → t, or None when either is missing
        or the two share a node (the route would not be simple).

        Both are walked a step at a time, alternately, and the walk stops at the first node they share:
        a via edge off the fastest route (into a side branch) gives paths that meet a few steps from a
        and b, so rejecting it costs those few steps, not two whole tree paths (issue 17: 4,650 full
        walks of ~300 nodes were 0.4 s on the 10,000-vertex hall). Same decisions as walking both
        paths and comparing len(set(nodes)) with len(nodes).
        """
        out_a, out_b = [a], [b]
        on_a, on_b = {a}, {b}
        if a == b:
            return None
        x, y = a, b
        while x != s or y != t:
            if x != s:
                x = pred_s[x]
                if x < 0 or x in on_b:
                    return None
                out_a.append(x)
                on_a.add(x)
            if y != t:
                y = pred_t[y]
                if y < 0 or y in on_a:
                    return None
                out_b.append(y)
                on_b.add(y)
        return out_a, out_b

    routes: list[Route] = []
    # A route is known by its node sequence and, when its via edge is not the cheapest of its parallel
    # edges (the one every other step uses), that edge and its position: the edge list follows from it.
    seen: set[tuple[object, ...]] = set()
    idx_list, a_list, b_list = idx.tolist(), a_end.tolist(), b_end.tolist()
    # For each route found: its node tuple, each node's position on it, and whether the start tree's
    # path to the node (goal tree's path from it) is the route's own prefix (suffix). A via edge (a, b)
    # that is a step of such a route with both flags set gives that route's node sequence again, so it
    # is known without walking the trees (most examined via edges are steps of the fastest route).
    found: list[tuple[tuple[int, ...], dict[int, int], list[bool], list[bool]]] = []

    def same_as_found(a: int, b: int) -> tuple[tuple[int, ...], int] | None:
        for nodes_t, pos, pre, suf in found:
            i = pos.get(a)
            if i is not None and pos.get(b) == i + 1 and pre[i] and suf[i + 1]:
                return nodes_t, i
        return None

    for j in np.argsort(cost, kind="stable")[: _VIA_EXAMINED_PER_ROUTE * max(k, 1)].tolist():
        if not math.isfinite(cost[j]) or len(routes) >= k:
            break
        a, b = a_list[j], b_list[j]
        known = same_as_found(a, b)
        if known is not None:
            nodes_t, via = known
            via_edge = idx_list[j]
            tree_edge = pair_edge[(a, b) if a < b else (b, a)]
            if ((nodes_t,) if via_edge == tree_edge else (nodes_t, via, via_edge)) in seen:
                continue
        paths = tree_paths(a, b)
        if paths is None:
            continue  # no path, or the two tree paths meet: not a simple route
        to_a, from_b = paths
        to_a.reverse()
        nodes = to_a + from_b
        via = len(to_a) - 1  # the position of the via edge (a, b) in the node list
        via_edge = idx_list[j]
        tree_edge = pair_edge[(a, b) if a < b else (b, a)]
        key = (tuple(nodes),) if via_edge == tree_edge else (tuple(nodes), via, via_edge)
        if key in seen:
            continue
        seen.add(key)
        edge_ids = [via_edge if m == via else pair_edge[(x, y) if x < y else (y, x)]
                    for m, (x, y) in enumerate(itertools.pairwise(nodes))]
        routes.append(_route_from_edges(vc, nodes, edge_ids))
        pre = [True] * len(nodes)
        for m in range(1, len(nodes)):
            pre[m] = pre[m - 1] and pred_s[nodes[m]] == nodes[m - 1]
        suf = [True] * len(nodes)
        for m in range(len(nodes) - 2, -1, -1):
            suf[m] = suf[m + 1] and pred_t[nodes[m]] == nodes[m + 1]
        found.append((key[0], {x: m for m, x in enumerate(nodes)}, pre, suf))  # type: ignore[misc]
    return routes


def candidate_routes(vc: VcGraph, k: int = 20, paper: Route | None = None,
                     shortest: Route | None = None) -> list[Route]:
    """Up to k distinct simple routes by increasing travel-time estimate, always incl. paper and shortest.

    Routes come from Yen's k-shortest simple paths (networkx.shortest_simple_paths) weighted by the
    estimate Σ ds/v_lim(s) per edge, or on roadmaps of more than YEN_MAX_EDGES passable edges from
    ``via_edge_routes``; the paper route and the shortest route are added if missing, so
    the list may hold k + 2 routes when k is small. A roadmap edge parallel to an earlier one (same two
    nodes) is routed through a mid-edge vertex of its own, so simple paths tell them apart. ``paper``
    and ``shortest`` may be passed in when already computed.
    """
    con = _require_connected(vc)
    paper = paper if paper is not None else search_paper(vc)
    shortest = shortest if shortest is not None else shortest_route(vc)
    if sum(1 for e in vc.roadmap.edges if _passable(e)) > YEN_MAX_EDGES:
        chosen = {r.edges: r for r in via_edge_routes(vc, k)}
        chosen.setdefault(paper.edges, paper)
        chosen.setdefault(shortest.edges, shortest)
        return sorted(chosen.values(), key=lambda r: r.time_estimate_s)
    import networkx as nx

    g = nx.Graph()
    rm = vc.roadmap
    for i, e in enumerate(rm.edges):
        if not _passable(e):
            continue
        t = _edge_time_estimate(e, vc.workspace)
        if g.has_edge(e.u, e.v):  # a parallel edge: route it through its own mid-edge vertex
            mid = ("e", i)
            g.add_edge(e.u, mid, weight=0.5 * t)
            g.add_edge(mid, e.v, weight=0.5 * t)
        else:
            g.add_edge(e.u, e.v, weight=t, index=i)
    found: dict[tuple[int, ...], Route] = {paper.edges: paper, shortest.edges: shortest}
    yen: list[Route] = []
    if con.start_node != con.goal_node:
        for path in nx.shortest_simple_paths(g, con.start_node, con.goal_node, weight="weight"):
            node_ids = [n for n in path if isinstance(n, int)]
            edge_ids = []
            for a, b in zip(path[:-1], path[1:], strict=True):
                if isinstance(b, tuple):
                    edge_ids.append(b[1])
                elif isinstance(a, int):
                    edge_ids.append(g[a][b]["index"])
            key = tuple(edge_ids)
            if key not in found:
                route = _route_from_edges(vc, node_ids, edge_ids)
                found[key] = route
            yen.append(found[key])
            if len(yen) >= k:
                break
    chosen = {r.edges: r for r in yen}
    chosen.setdefault(paper.edges, paper)
    chosen.setdefault(shortest.edges, shortest)
    return sorted(chosen.values(), key=lambda r: r.time_estimate_s)


def plan_routes(workspace: Workspace, start: Pose, goal: Pose, k: int = 20, max_chord_m: float = 0.02,
                roadmap: Roadmap | None = None) -> RouteSet:
    """One call for the planner: roadmap, connection, G^v, and the paper, shortest and candidate routes."""
    with paused_gc():
        return _plan_routes(workspace, start, goal, k, max_chord_m, roadmap)


def _plan_routes(workspace: Workspace, start: Pose, goal: Pose, k: int, max_chord_m: float,
                 roadmap: Roadmap | None) -> RouteSet:
    base = roadmap if roadmap is not None else build_roadmap(workspace, max_chord_m)
    connected = connect_endpoints(base, workspace, start, goal, max_chord_m)
    vc = build_vcgraph(connected, workspace)
    paper = search_paper(vc)
    shortest = shortest_route(vc)
    candidates = candidate_routes(vc, k, paper, shortest)
    return RouteSet(base, vc, paper, shortest, candidates)
