"""The roadmap: the generalized Voronoi diagram (GVD) of the free space's wall and obstacle segments.

Built exactly with pyvoronoi (Boost.Polygon) from the rings of the free-space polygon
(boundary − union(obstacles)), translated to the world's centre, snapped to an integer grid of
1/scaling_factor m (factor 10**k ≤ 1e5 with half-extent·factor < 1e9, so it fits Boost's int32) and
noded by shapely, so that input segments meet only at shared endpoints (what Boost requires).

What is kept: primary, finite GVD edges that lie in the free space and keep a positive distance to the
walls. Dropped: secondary edges (a segment and its own endpoint), spokes into concave free-space corners
(an edge whose distance to the walls reaches 0 at an end), edges inside obstacles or outside the wall.
Zero-length edges (cocircular sites) are contracted. Chains through degree-2 vertices (left where a
spoke was dropped) are merged, so that nodes are the GVD's branch points and dead ends, as in the
paper's §5; then every edge is also split at the interior maxima of its clearance profile (prominence
≥ 5 mm), so each edge holds one saddle between two maxima. A ring with no branch point (around a lone
obstacle) is cut at its maxima the same way. No edge joins a node to itself.

Discretisation tolerance: every edge is a polyline with chords ≤ ``max_chord_m``. Parabolic arcs
(point site vs segment site, focus distance p) also use chords h ≤ √(8·p·sagitta_m), so the chord's
sagitta h²/(8·curvature radius) stays under ``sagitta_m``; the same bound is applied to the convex
distance profile of point-point bisectors. With the default sagitta_m = 0.25 mm, the clearance
linearly interpolated between polyline points is within 0.5 mm of the true clearance of the polyline
(the distance to a point site has second derivative ≤ 1/d with d ≥ p/2 on the arc). Each arc's apex
(its clearance minimum) and each point-point bisector's midpoint are polyline points.

Clearance is the robot clearance (distance − radius − margin). At polyline points it is the distance to
the edge's own Voronoi site, which on the GVD is the distance to the nearest wall (within half a grid
step, 5 µm for rooms up to 20 km, of Workspace.clearance). Edges whose clearance is ≤ 0 somewhere (too
narrow for the robot) are kept in the topology with their saddle clearance; the search excludes them.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
import pyvoronoi
import shapely
from numpy.typing import NDArray

from create_vc.errors import InputError
from create_vc.workspace import Workspace

FloatArray = NDArray[np.float64]

# pyvoronoi stores coordinate × factor in a C int: keep |value| below this (int32 max is 2.147e9).
_INT_LIMIT = 1e9
_MAX_FACTOR_EXPONENT = 5  # at most a 10 µm grid
# Two Boost vertices closer than this are one node (cocircular sites give zero-length edges).
_SAME_VERTEX_M = 1e-7
# A clearance maximum inside an edge becomes a node when it rises this much above its neighbouring minima.
_PEAK_PROMINENCE_M = 0.005


@dataclass(frozen=True)
class RoadmapEdge:
    """One GVD edge between nodes ``u`` and ``v`` with its geometry and robot-clearance profile."""

    u: int
    v: int
    points: FloatArray  # (K, 2) polyline from node u to node v, in m
    clearance: FloatArray  # (K,) robot clearance (after radius and margin) at the points, in m
    length_m: float
    saddle_index: int  # index into points of the clearance minimum (middle of a plateau): the Type I point
    saddle_clearance_m: float  # the minimum of clearance (exact; clearance[saddle_index] is within 1 µm)
    parabolic: bool  # True when any part of the edge is a parabolic arc

    @property
    def saddle_point(self) -> tuple[float, float]:
        x, y = self.points[self.saddle_index]
        return (float(x), float(y))


@dataclass(frozen=True)
class Roadmap:
    """The pruned GVD: node positions and clearances, and the edges joining them."""

    nodes: FloatArray  # (N, 2) in m
    node_clearance: FloatArray  # (N,) robot clearance at the nodes, in m
    edges: tuple[RoadmapEdge, ...]
    scaling_factor: int = field(default=1, compare=False)  # pyvoronoi grid: 1/scaling_factor m

    def graph(self) -> nx.MultiGraph:
        """The roadmap as a networkx MultiGraph; edge key and attribute "index" index ``edges``."""
        g = nx.MultiGraph()
        for i, (x, y) in enumerate(self.nodes):
            g.add_node(i, pos=(float(x), float(y)), clearance=float(self.node_clearance[i]))
        for i, e in enumerate(self.edges):
            g.add_edge(e.u, e.v, key=i, index=i, length=e.length_m, saddle_clearance=e.saddle_clearance_m)
        return g


# ---- helpers ---------------------------------------------------------------------------------------


def choose_scaling_factor(half_extent_m: float) -> int:
    """Largest 10**k (k ≤ 5) with half_extent·10**k < 1e9, so scaled coordinates fit pyvoronoi's int32."""
    for k in range(_MAX_FACTOR_EXPONENT, -1, -1):
        if half_extent_m * 10**k < _INT_LIMIT:
            return int(10**k)
    raise InputError(f"world is too large for the roadmap: half extent {half_extent_m:g} m exceeds 1e9 m")


def saddle_index(points: FloatArray, clearance: FloatArray, tolerance_m: float = 1e-6) -> int:
    """Index of the clearance minimum; on a plateau (a corridor of constant width), its middle point."""
    low = np.flatnonzero(clearance <= clearance.min() + tolerance_m)
    if len(low) == 1:
        return int(low[0])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    # The first contiguous run of minimal points, and the point nearest its arc-length middle.
    run_end = int(np.argmax(np.diff(low) > 1)) if np.any(np.diff(low) > 1) else len(low) - 1
    run = low[: run_end + 1]
    middle = 0.5 * (s[run[0]] + s[run[-1]])
    return int(run[np.argmin(np.abs(s[run] - middle))])


def _input_segments(workspace: Workspace, origin: FloatArray, factor: int) -> NDArray[np.int64]:
    """The free space's rings as integer segments (M, 2, 2), snapped and noded: they meet only at ends."""
    grid = 1.0 / factor
    free = shapely.transform(workspace.free_space, lambda c: c - origin)
    free = shapely.set_precision(free, grid)
    lines = shapely.unary_union(shapely.boundary(free), grid_size=grid)  # nodes touching rings
    segments: set[tuple[int, int, int, int]] = set()
    for part in shapely.get_parts(lines):
        coords = np.rint(np.asarray(part.coords) * factor).astype(np.int64)
        for (x1, y1), (x2, y2) in zip(coords[:-1], coords[1:], strict=True):
            if (x1, y1) == (x2, y2):
                continue
            key = (x1, y1, x2, y2) if (x1, y1) < (x2, y2) else (x2, y2, x1, y1)
            segments.add((int(key[0]), int(key[1]), int(key[2]), int(key[3])))
    return np.array(sorted(segments), dtype=np.int64).reshape(-1, 2, 2)


def _site(pv: pyvoronoi.Pyvoronoi, cell: object, factor: int) -> FloatArray:
    """A cell's input site in (translated) metres: (1, 2) for a point, (2, 2) for a segment."""
    if cell.contains_point:  # type: ignore[attr-defined]
        return np.asarray([pv.RetrievePoint(cell)], dtype=float) / factor
    return np.asarray(pv.RetrieveSegment(cell), dtype=float) / factor


def _site_distance(site: FloatArray, pts: FloatArray) -> FloatArray:
    """Distance from points (N, 2) to a point site (1, 2) or segment site (2, 2)."""
    if len(site) == 1:
        return np.hypot(*(pts - site[0]).T)
    a, b = site
    d = b - a
    t = np.clip(((pts - a) @ d) / max(float(d @ d), 1e-300), 0.0, 1.0)
    return np.hypot(*(pts - (a + t[:, None] * d)).T)


def _subdivide(a: FloatArray, b: FloatArray, step: float) -> FloatArray:
    """Points from a to b (both included) with spacing ≤ step."""
    n = max(1, math.ceil(float(np.hypot(*(b - a))) / step))
    return a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a)


def _parabola(focus: FloatArray, seg: FloatArray, p0: FloatArray, p1: FloatArray,
              max_chord: float, sagitta: float) -> FloatArray:
    """Polyline of the parabolic GVD arc from p0 to p1, equidistant from ``focus`` and segment ``seg``."""
    a, b = seg
    t = (b - a) / np.hypot(*(b - a))
    n = np.array([-t[1], t[0]])
    if (focus - a) @ n < 0:
        n = -n
    p = float((focus - a) @ n)  # focus height above the directrix
    uf = float((focus - a) @ t)
    u0, u1 = float((p0 - a) @ t), float((p1 - a) @ t)
    if p < 1e-9:
        return np.stack([p0, p1])
    h_sag = math.sqrt(8.0 * p * sagitta)
    direction = 1.0 if u1 >= u0 else -1.0
    us = [u0]
    u = u0
    while (u1 - u) * direction > 0:
        slope = abs(u - uf) / p
        h = min(h_sag, max_chord / math.sqrt(1.0 + slope * slope))
        # The chord is steepest at its end farther from the apex: bound its length with that slope.
        slope = max(slope, abs(u + direction * h - uf) / p)
        h = min(h, max_chord / math.sqrt(1.0 + slope * slope))
        nxt = u + direction * h
        # Put the apex (the clearance minimum of the arc) on the polyline when the arc passes it.
        if (uf - u) * direction > 1e-12 and (nxt - uf) * direction > 0 and (u1 - uf) * direction > 1e-12:
            nxt = uf
        if (nxt - u1) * direction >= -1e-12:
            break
        us.append(nxt)
        u = nxt
    us.append(u1)
    uu = np.asarray(us)
    w = ((uu - uf) ** 2 + p * p) / (2.0 * p)
    pts = a + uu[:, None] * t + w[:, None] * n
    pts[0], pts[-1] = p0, p1  # keep Boost's exact vertices at the ends
    return pts


def _point_bisector(s1: FloatArray, s2: FloatArray, p0: FloatArray, p1: FloatArray,
                    max_chord: float, sagitta: float) -> FloatArray:
    """Polyline of the straight bisector of two point sites, with the clearance minimum included."""
    mid = 0.5 * (s1 + s2)
    d = p1 - p0
    length2 = float(d @ d)
    half_gap = 0.5 * float(np.hypot(*(s2 - s1)))
    step = min(max_chord, math.sqrt(8.0 * max(half_gap, 1e-9) * sagitta))
    tm = float((mid - p0) @ d) / length2 if length2 > 0 else 0.0
    if 1e-9 < tm < 1 - 1e-9:
        m = p0 + tm * d
        return np.concatenate([_subdivide(p0, m, step)[:-1], _subdivide(m, p1, step)])
    return _subdivide(p0, p1, step)


@dataclass
class _RawEdge:
    a: int
    b: int
    points: FloatArray  # (K, 3): x, y (translated) and the distance to the walls at each point
    parabolic: bool
    loop: bool = False  # a closed ring of degree-2 vertices: a and b are an arbitrary anchor


def _merge_chains(raw: list[_RawEdge], height: dict[int, float]) -> list[_RawEdge]:
    """Merge chains through degree-2 vertices into single edges between the remaining vertices.

    A loop made only of degree-2 vertices (a ring around an obstacle) is anchored at its vertex of
    largest ``height`` (distance to the walls) and comes out as a loop edge from that vertex to itself.
    """
    degree: dict[int, int] = {}
    incident: dict[int, list[int]] = {}
    for i, e in enumerate(raw):
        for v in (e.a, e.b):
            degree[v] = degree.get(v, 0) + 1
            incident.setdefault(v, []).append(i)
    keep = {v for v, d in degree.items() if d != 2}
    used = [False] * len(raw)
    merged: list[_RawEdge] = []

    def walk(start: int, first: int) -> _RawEdge:
        pieces: list[FloatArray] = []
        parabolic = False
        v, ei = start, first
        while True:
            used[ei] = True
            e = raw[ei]
            pts = e.points if e.a == v else e.points[::-1]
            pieces.append(pts if not pieces else pts[1:])
            parabolic = parabolic or e.parabolic
            v = e.b if e.a == v else e.a
            nxt = [j for j in incident[v] if not used[j]]
            if v in keep or not nxt:
                return _RawEdge(start, v, np.concatenate(pieces), parabolic)
            ei = nxt[0]

    for v in sorted(keep):
        for ei in incident[v]:
            if not used[ei]:
                merged.append(walk(v, ei))
    while not all(used):
        first = used.index(False)
        start = raw[first].a
        loop, v, j, visited = [start], start, first, {first}
        while True:
            v = raw[j].b if raw[j].a == v else raw[j].a
            if v == start:
                break
            loop.append(v)
            j = next(k for k in incident[v] if k not in visited)
            visited.add(j)
        anchor = max(loop, key=lambda u: height[u])
        keep.add(anchor)
        ring = walk(anchor, next(k for k in incident[anchor] if not used[k]))
        merged.append(_RawEdge(ring.a, ring.b, ring.points, ring.parabolic, loop=True))
    return merged


def _halfway(points: FloatArray) -> int:
    """Index of the interior polyline point nearest half the arc length."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points[:, :2], axis=0).T))])
    return int(np.clip(np.searchsorted(s, s[-1] / 2.0), 1, len(points) - 2))


def _peaks(d: FloatArray, prominence: float) -> list[int]:
    """Interior local maxima of a profile with at least ``prominence`` (middle index of a plateau).

    Prominence of a peak: its height above the higher of the lowest points between it and the nearest
    higher point on each side (or the profile's end). Written here because importing scipy.signal
    costs about 2 s.
    """
    n = len(d)
    found: list[int] = []
    i = 1
    while i < n - 1:
        if d[i] > d[i - 1]:
            j = i
            while j + 1 < n and d[j + 1] == d[i]:
                j += 1  # a plateau from i to j
            if j + 1 < n and d[j + 1] < d[i]:
                peak = (i + j) // 2
                left = d[:i]
                higher = np.flatnonzero(left > d[i])
                left_base = float(left[higher[-1] + 1 :].min()) if len(higher) else float(left.min())
                right = d[j + 1 :]
                higher = np.flatnonzero(right > d[i])
                right_base = float(right[: higher[0]].min()) if len(higher) else float(right.min())
                if d[i] - max(left_base, right_base) >= prominence:
                    found.append(peak)
            i = j + 1
        else:
            i += 1
    return found


def _split_at_maxima(edges: list[_RawEdge], vertex_xy: dict[int, FloatArray], prominence: float
                     ) -> list[_RawEdge]:
    """Split edges at interior local maxima of their distance profile, so each edge has one saddle.

    A maximum must have a topographic prominence of ``prominence`` (see _peaks; on a plateau, its
    middle point is taken). A ring (``loop``) is cut at all its maxima, found on the ring re-started at
    its clearance minimum; an edge from a node back to itself with a single maximum is also cut half
    way round, so that every edge joins two distinct nodes.
    """
    next_id = max(vertex_xy, default=-1) + 1
    out: list[_RawEdge] = []

    def new_node(p: FloatArray) -> int:
        nonlocal next_id
        vertex_xy[next_id] = p[:2]
        next_id += 1
        return next_id - 1

    def cut(points: FloatArray, a: int, b: int, at: list[int], parabolic: bool) -> None:
        ids = [a, *(new_node(points[k]) for k in at), b]
        for (k0, k1), (u, v) in zip(itertools.pairwise([0, *at, len(points) - 1]), itertools.pairwise(ids),
                                    strict=True):
            out.append(_RawEdge(u, v, points[k0 : k1 + 1], parabolic))

    for e in edges:
        d = e.points[:, 2]
        if e.loop and len(e.points) > 3:
            n = len(e.points) - 1  # points[0] and points[n] are the same anchor vertex
            m = int(np.argmin(d[:n]))
            ring = np.concatenate([e.points[m:n], e.points[: m + 1]])
            ring_d = ring[:, 2]
            peaks = list(_peaks(ring_d, prominence)) or [int(np.argmax(ring_d[1:-1])) + 1]
            first, last = peaks[0], peaks[-1]
            wrap = np.concatenate([ring[last:n], ring[: first + 1]])
            if len(peaks) == 1:  # rotate to start at the only maximum, then cut half way round
                node = new_node(ring[first])
                cut(wrap, node, node, [_halfway(wrap)], e.parabolic)
                continue
            ids = [new_node(ring[k]) for k in peaks]
            for (k0, k1), (u, v) in zip(itertools.pairwise(peaks), itertools.pairwise(ids), strict=True):
                out.append(_RawEdge(u, v, ring[k0 : k1 + 1], e.parabolic))
            out.append(_RawEdge(ids[-1], ids[0], wrap, e.parabolic))
            continue
        peaks = _peaks(d, prominence)
        if e.a == e.b and not peaks:
            peaks = [_halfway(e.points)]
        cut(e.points, e.a, e.b, peaks, e.parabolic)
    return out


def build_roadmap(workspace: Workspace, max_chord_m: float = 0.02, sagitta_m: float = 0.00025) -> Roadmap:
    """The pruned GVD of ``workspace``'s free space, with polylines and clearance profiles per edge."""
    if max_chord_m <= 0 or sagitta_m <= 0:
        raise ValueError("max_chord_m and sagitta_m must be positive")
    minx, miny, maxx, maxy = workspace.bounds
    origin = np.array([round((minx + maxx) / 2.0), round((miny + maxy) / 2.0)], dtype=float)
    half_extent = float(np.max(np.abs(np.array([minx, maxx, miny, maxy]) - np.repeat(origin, 2))))
    factor = choose_scaling_factor(half_extent + 1.0)
    segments = _input_segments(workspace, origin, factor)
    pv = pyvoronoi.Pyvoronoi(factor)
    for (x1, y1), (x2, y2) in segments:
        pv.AddSegment([[x1 / factor, y1 / factor], [x2 / factor, y2 / factor]])
    pv.Construct()
    vertices = np.array([[v.X, v.Y] for v in pv.GetVertices()], dtype=float).reshape(-1, 2)
    edges = pv.GetEdges()
    cells = pv.GetCells()
    zero = 2.5 / factor  # distance to the walls that counts as touching them (grid rounding)

    # Contract zero-length edges (cocircular sites) with a union-find over Boost vertices.
    parent = list(range(len(vertices)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    candidates = []
    for i, e in enumerate(edges):
        if i > e.twin or not e.is_primary or e.start < 0 or e.end < 0:
            continue
        if np.hypot(*(vertices[e.start] - vertices[e.end])) < _SAME_VERTEX_M:
            parent[find(e.start)] = find(e.end)
            continue
        candidates.append(i)

    raw: list[_RawEdge] = []
    for i in candidates:
        e = edges[i]
        site_a = _site(pv, cells[e.cell], factor)
        site_b = _site(pv, cells[edges[e.twin].cell], factor)
        p0, p1 = vertices[e.start], vertices[e.end]
        ends = _site_distance(site_a, np.stack([p0, p1]))
        if ends.min() <= zero:
            continue  # a spoke into a concave corner: its clearance reaches 0
        if not e.is_linear:
            focus, seg = (site_a, site_b) if len(site_a) == 1 else (site_b, site_a)
            pts = _parabola(focus[0], seg, p0, p1, max_chord_m, sagitta_m)
        elif len(site_a) == 1 and len(site_b) == 1:
            pts = _point_bisector(site_a[0], site_b[0], p0, p1, max_chord_m, sagitta_m)
        else:
            pts = _subdivide(p0, p1, max_chord_m)
        middle = pts[len(pts) // 2] if len(pts) > 2 else 0.5 * (pts[0] + pts[-1])
        if not shapely.contains_xy(workspace.free_space, *(middle + origin)):
            continue  # inside an obstacle or outside the boundary
        with_distance = np.column_stack([pts, _site_distance(site_a, pts)])
        raw.append(_RawEdge(find(e.start), find(e.end), with_distance, not e.is_linear))

    raw = [r for r in raw if r.a != r.b or len(r.points) > 2]
    vertex_xy = {v: vertices[v] for r in raw for v in (r.a, r.b)}
    xy = np.array(list(vertex_xy.values())).reshape(-1, 2) + origin
    height = dict(zip(vertex_xy, workspace.distance(xy), strict=True))
    merged = _merge_chains(raw, height)
    if not merged:
        return _lone_node(workspace, vertices, origin, factor)
    merged = _split_at_maxima(merged, vertex_xy, _PEAK_PROMINENCE_M)
    kept = sorted({v for m in merged for v in (m.a, m.b)})
    index = {v: k for k, v in enumerate(kept)}
    nodes = np.array([vertex_xy[v] for v in kept], dtype=float) + origin
    node_clearance = workspace.clearance(nodes)
    out: list[RoadmapEdge] = []
    for m in merged:
        pts = m.points[:, :2] + origin
        pts[0], pts[-1] = nodes[index[m.a]], nodes[index[m.b]]
        # On the GVD the nearest wall is the edge's own site, so the site distance is the distance to
        # the walls (of the snapped input: within half a grid step of Workspace.distance).
        clearance = m.points[:, 2] - workspace.inflation_m
        saddle = saddle_index(pts, clearance)
        length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
        out.append(RoadmapEdge(index[m.a], index[m.b], pts, clearance, length, saddle,
                               float(clearance.min()), m.parabolic))
    return Roadmap(nodes, node_clearance, tuple(out), factor)


def _lone_node(workspace: Workspace, vertices: FloatArray, origin: FloatArray, factor: int) -> Roadmap:
    """A roadmap without edges (e.g. a square room, whose GVD is only spokes): its most open vertex."""
    if len(vertices) == 0:
        return Roadmap(np.zeros((0, 2)), np.zeros(0), (), factor)
    pts = vertices + origin
    clearance = workspace.clearance(pts)
    best = int(np.argmax(clearance))
    return Roadmap(pts[best : best + 1].copy(), clearance[best : best + 1].copy(), (), factor)
