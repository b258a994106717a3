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

Everything up to the edge polylines is done on arrays (``_primary_edges``): Boost's output is read
once, spokes and edges outside the free space are dropped before any edge is discretised, and all
lines and parabolic arcs are sampled in bulk; at 10,000 obstacle vertices that is 4x faster than one
edge at a time.

Discretisation tolerance: every edge is a polyline with chords ≤ ``max_chord_m``. Parabolic arcs
(point site vs segment site, focus distance p) also use steps h ≤ √(8·p·sagitta_m) along the directrix,
so the chord's
sagitta h²/(8·curvature radius) stays under ``sagitta_m``; the same bound is applied to the convex
distance profile of point-point bisectors. With the default sagitta_m = 0.25 mm, the clearance
linearly interpolated between polyline points is within 0.5 mm of the true clearance of the polyline
(the distance to a point site has second derivative ≤ 1/d with d ≥ p/2 on the arc). Each arc's apex
(its clearance minimum) and each point-point bisector's midpoint are polyline points.

Clearance is the robot clearance (distance − radius − margin). At polyline points it is the distance to
the edge's own Voronoi site, which on the GVD is the distance to the nearest wall (within half a grid
step, 5 µm for rooms up to 20 km, of Workspace.clearance). Edges whose clearance is ≤ 0 somewhere (too
narrow for the robot) are kept in the topology with their saddle clearance; the search excludes them.

Length: about 700 lines, one stage of the pipeline (pyvoronoi's diagram → pruned, merged roadmap edges)
whose steps are vectorized over all edges at once and share the per-roadmap arrays; they are kept together
so the array layout the speed-ups rely on (issue 17) stays in one place.
"""

from __future__ import annotations

import gc
import itertools
import operator
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pyvoronoi
import shapely
from numpy.typing import NDArray

if TYPE_CHECKING:  # networkx costs 0.3-0.6 s to import: only where a graph is built
    import networkx as nx

from create_vc.errors import InputError
from create_vc.planner.workspace import Workspace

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
        import networkx as nx

        g = nx.MultiGraph()
        for i, (x, y) in enumerate(self.nodes):
            g.add_node(i, pos=(float(x), float(y)), clearance=float(self.node_clearance[i]))
        for i, e in enumerate(self.edges):
            g.add_edge(e.u, e.v, key=i, index=i, length=e.length_m, saddle_clearance=e.saddle_clearance_m)
        return g


# ---- helpers ---------------------------------------------------------------------------------------


@contextmanager
def paused_gc() -> Iterator[None]:
    """Pause Python's cyclic garbage collector for an allocation-heavy stage, then restore it.

    The planner's stages allocate hundreds of thousands of small objects (edges, cells, arcs), none of
    them in reference cycles; each allocation burst triggers full collections that scan every live
    object, which cost a third of the planning time at 10,000 obstacle vertices. Reference counting
    still frees everything as usual; a collection runs at the next allocation after the stage.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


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


def _sorted_unique_segments(a: NDArray[np.int64], b: NDArray[np.int64]) -> NDArray[np.int64]:
    """Each segment once, its lexicographically smaller end first, the rows sorted (np.unique(rows,
    axis=0)'s result, by one lexsort: np.unique on rows also imports numpy.ma, 11 ms of a CLI start)."""
    swap = (a[:, 0] > b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] > b[:, 1]))
    first = np.where(swap[:, None], b, a)
    second = np.where(swap[:, None], a, b)
    rows = np.column_stack((first, second)).astype(np.int64)
    rows = rows[np.lexsort((rows[:, 3], rows[:, 2], rows[:, 1], rows[:, 0]))]
    if len(rows) > 1:
        rows = rows[np.concatenate(([True], np.any(rows[1:] != rows[:-1], axis=1)))]
    return rows.reshape(-1, 2, 2)


#: The fast path of ``_input_segments`` needs non-neighbouring wall segments this many grid steps apart.
_CLEAR_GRID_STEPS = 3.0


def _snapped_if_clear(workspace: Workspace, origin: FloatArray, factor: int) -> NDArray[np.int64] | None:
    """The rings' segments rounded to the grid, when that is provably what snapping and noding give.

    When no two wall segments come within 3 grid steps of each other except neighbours on one ring
    (whose far ends also stay 3 steps off the other), moving every vertex by at most half a diagonal
    step can neither make segments cross or touch nor collapse one, so shapely's set_precision and
    noding union leave exactly the rounded segments; no coordinate may lie within 1e-6 step of a
    rounding tie (GEOS and numpy could round it apart). Returns None when the test fails.
    """
    rings = shapely.get_rings(shapely.get_parts(workspace.free_space))
    coords, ring = shapely.get_coordinates(rings, return_index=True)
    same = ring[:-1] == ring[1:]
    pos = np.flatnonzero(same)  # segment k runs from coords[pos[k]] to coords[pos[k] + 1]
    if pos.size == 0:
        return None
    scaled = (coords - origin) * factor
    frac = scaled - np.floor(scaled)
    if np.any(np.abs(frac - 0.5) < 1e-6):
        return None
    a, b = coords[pos], coords[pos + 1]
    near = _CLEAR_GRID_STEPS / factor
    tree = shapely.STRtree(shapely.linestrings(np.stack((a, b), axis=1)))
    lo, hi = np.minimum(a, b) - near, np.maximum(a, b) + near
    i, j = tree.query(shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1]))  # boxes: 4x faster than dwithin
    seg_ring = ring[pos]
    # Neighbours on one ring: consecutive segments, and the last and first of a ring.
    first_of_ring = np.concatenate(([True], seg_ring[1:] != seg_ring[:-1]))
    ring_first = np.maximum.accumulate(np.where(first_of_ring, np.arange(pos.size), 0))
    ring_last = np.concatenate((np.flatnonzero(first_of_ring)[1:] - 1, [pos.size - 1]))[
        np.cumsum(first_of_ring) - 1]
    nxt = np.where(np.arange(pos.size) == ring_last, ring_first, np.arange(pos.size) + 1)
    pairs = i != j
    i, j = i[pairs], j[pairs]
    neighbours = (nxt[i] == j) | (nxt[j] == i)
    if np.any(ring_last - ring_first < 2):
        return None
    others = ~neighbours
    if np.any(_segment_distances(a[i[others]], b[i[others]], a[j[others]], b[j[others]]) < near):
        return None
    i, j = i[neighbours], j[neighbours]
    # Neighbours: the far end of each must stay clear of the other segment (no spike to collapse).
    far_i = np.where((nxt[i] == j)[:, None], a[i], b[i])
    far_j = np.where((nxt[i] == j)[:, None], b[j], a[j])
    if (np.any(_point_segment_distances(far_i, a[j], b[j]) < near)
            or np.any(_point_segment_distances(far_j, a[i], b[i]) < near)):
        return None
    ints = np.rint(scaled).astype(np.int64)
    sa, sb = ints[pos], ints[pos + 1]
    moved = np.any(sa != sb, axis=1)
    return _sorted_unique_segments(sa[moved], sb[moved])


def _segment_distances(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> FloatArray:
    """Distance between segments a[i]→b[i] and c[i]→d[i]: 0 if they cross, else the least end distance."""
    def orient(p: FloatArray, q: FloatArray, r: FloatArray) -> FloatArray:
        return (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])

    cross = (orient(a, b, c) * orient(a, b, d) < 0.0) & (orient(c, d, a) * orient(c, d, b) < 0.0)
    ends = np.minimum.reduce([_point_segment_distances(a, c, d), _point_segment_distances(b, c, d),
                              _point_segment_distances(c, a, b), _point_segment_distances(d, a, b)])
    return np.where(cross, 0.0, ends)


def _input_segments(workspace: Workspace, origin: FloatArray, factor: int) -> NDArray[np.int64]:
    """The free space's rings as integer segments (M, 2, 2), snapped and noded: they meet only at ends."""
    fast = _snapped_if_clear(workspace, origin, factor)
    if fast is not None:
        return fast
    grid = 1.0 / factor
    free = shapely.transform(workspace.free_space, lambda c: c - origin)
    free = shapely.set_precision(free, grid)
    lines = shapely.unary_union(shapely.boundary(free), grid_size=grid)  # nodes touching rings
    coords, part = shapely.get_coordinates(shapely.get_parts(lines), return_index=True)
    ints = np.rint(coords * factor).astype(np.int64)
    a, b = ints[:-1], ints[1:]
    same_part = part[:-1] == part[1:]
    moved = np.any(a != b, axis=1)
    return _sorted_unique_segments(a[same_part & moved], b[same_part & moved])


@dataclass
class _RawEdge:
    a: int
    b: int
    points: FloatArray  # (K, 3): x, y (translated) and the distance to the walls at each point
    parabolic: bool
    loop: bool = False  # a closed ring of degree-2 vertices: a and b are an arbitrary anchor


@dataclass(frozen=True)
class _RawEdges:
    """Boost's kept primary edges, before chains are merged: edge i runs from vertex a[i] to b[i], and
    its polyline is rows start[i] … start[i] + count[i] − 1 of ``points`` (x, y and the distance to the
    walls, translated). Arrays, not one object per edge: there are 25,000 of them at 10,000 vertices."""

    a: NDArray[np.intp]
    b: NDArray[np.intp]
    points: FloatArray  # (P, 3)
    start: NDArray[np.intp]
    count: NDArray[np.intp]
    parabolic: NDArray[np.bool_]

    def select(self, mask: NDArray[np.bool_]) -> _RawEdges:
        return _RawEdges(self.a[mask], self.b[mask], self.points, self.start[mask], self.count[mask],
                         self.parabolic[mask])


def _merge_chains(raw: _RawEdges) -> list[_RawEdge]:
    """Merge chains through degree-2 vertices into single edges between the remaining vertices.

    A loop made only of degree-2 vertices (a ring around an obstacle) is anchored at its vertex of
    largest height (distance to the walls: of a vertex, the value at the end of the last edge ending
    there, else at the start of the last edge starting there) and comes out as a loop edge from that
    vertex to itself. The walks run over plain Python lists; each merged polyline is then one slice of
    a single gather of the raw rows (each piece reversed where walked backwards, its first row dropped
    after the first piece), the same values as concatenating the pieces one chain at a time.
    """
    n = len(raw.a)
    a, b = raw.a.tolist(), raw.b.tolist()
    ends = np.column_stack((raw.a, raw.b)).ravel()  # a0, b0, a1, b1, …: incident lists in edge order
    degree = np.bincount(ends) if n else np.zeros(0, dtype=np.intp)
    order = np.argsort(ends, kind="stable")
    edge_of = (order // 2).tolist()
    sorted_ends = ends[order]
    cuts = np.flatnonzero(sorted_ends[1:] != sorted_ends[:-1]) + 1
    bounds = np.concatenate(([0], cuts, [ends.size])).tolist()
    incident: dict[int, list[int]] = {
        v: edge_of[bounds[k] : bounds[k + 1]] for k, v in enumerate(sorted_ends[np.array(bounds[:-1],
                                                                                      dtype=np.intp)].tolist())
    } if n else {}
    is_keep = ((degree > 0) & (degree != 2)).tolist()
    used = [False] * n
    chains: list[tuple[int, int, list[int], bool]] = []  # (start, end, pieces, loop); piece ~j: j reversed

    def walk(start: int, first: int, loop: bool) -> None:
        pieces: list[int] = []
        v, ei = start, first
        while True:
            used[ei] = True
            forward = a[ei] == v
            pieces.append(ei if forward else ~ei)
            v = b[ei] if forward else a[ei]
            if is_keep[v]:
                break
            x, y = incident[v]  # a vertex not kept has degree 2: go on along its first unused edge
            if not used[x]:
                ei = x
            elif not used[y]:
                ei = y
            else:
                break
        chains.append((start, v, pieces, loop))

    for v in np.flatnonzero(np.asarray(is_keep, dtype=bool)).tolist():
        for ei in incident[v]:
            if not used[ei]:
                forward = a[ei] == v
                w = b[ei] if forward else a[ei]
                if is_keep[w]:  # a chain of one edge (most of them): walk's first step, inline
                    used[ei] = True
                    chains.append((v, w, [ei if forward else ~ei], False))
                else:
                    walk(v, ei, False)
    height: dict[int, float] | None = None
    while True:
        try:
            first = used.index(False)
        except ValueError:
            break
        if height is None:
            first_d = raw.points[raw.start, 2].tolist()
            last_d = raw.points[raw.start + raw.count - 1, 2].tolist()
            height = dict(zip(a, first_d, strict=True))
            height.update(zip(b, last_d, strict=True))
        start = a[first]
        ring, v, j, visited = [start], start, first, {first}
        while True:
            v = b[j] if a[j] == v else a[j]
            if v == start:
                break
            ring.append(v)
            j = next(k for k in incident[v] if k not in visited)
            visited.add(j)
        hv = height
        anchor = max(ring, key=lambda u: hv[u])
        is_keep[anchor] = True
        walk(anchor, next(k for k in incident[anchor] if not used[k]), True)
    if not chains:
        return []
    # One gather for all chains: piece rows forward (start + skip + i) or backward (end − 1 − skip − i).
    codes = np.array([c for chain in chains for c in chain[2]], dtype=np.intp)
    per_chain = np.array([len(chain[2]) for chain in chains], dtype=np.intp)
    backward = codes < 0
    edge = np.where(backward, ~codes, codes)
    skip = np.ones(codes.size, dtype=np.intp)
    chain_first_piece = np.concatenate(([0], np.cumsum(per_chain)[:-1]))
    skip[chain_first_piece] = 0
    rows_per_piece = raw.count[edge] - skip
    piece_first_row = np.concatenate(([0], np.cumsum(rows_per_piece)[:-1]))
    local = np.arange(int(rows_per_piece.sum())) - np.repeat(piece_first_row, rows_per_piece)
    p_start = np.repeat(raw.start[edge] + skip, rows_per_piece)
    p_last = np.repeat(raw.start[edge] + raw.count[edge] - 1 - skip, rows_per_piece)
    rows = np.where(np.repeat(backward, rows_per_piece), p_last - local, p_start + local)
    gathered = raw.points[rows]
    chain_rows = np.add.reduceat(rows_per_piece, chain_first_piece).tolist()
    chain_parabolic = np.logical_or.reduceat(raw.parabolic[edge], chain_first_piece).tolist()
    merged: list[_RawEdge] = []
    r0 = 0
    for (u, v, _, loop), nr, par in zip(chains, chain_rows, chain_parabolic, strict=True):
        merged.append(_RawEdge(u, v, gathered[r0 : r0 + nr], par, loop))
        r0 += nr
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
    step = np.diff(d)
    rises = np.flatnonzero(step > 0.0)
    if rises.size == 0 or not np.any(step[rises[0] :] < 0.0):
        return []  # no rise followed by a fall (a valley or a monotone profile): no interior maximum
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


def _may_peak(edges: list[_RawEdge]) -> NDArray[np.bool_]:
    """Per edge, whether its distance profile rises and later falls (else ``_peaks`` finds nothing)."""
    if not edges:
        return np.zeros(0, dtype=bool)
    counts = np.array([len(e.points) for e in edges], dtype=np.intp)
    d = np.concatenate([e.points[:, 2] for e in edges])
    step = np.diff(d)
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    step[starts[1:] - 1] = 0.0  # the step from one edge's last point to the next edge's first
    at = np.arange(step.size)
    first_rise = np.minimum.reduceat(np.where(step > 0.0, at, step.size), starts)
    last_fall = np.maximum.reduceat(np.where(step < 0.0, at, -1), starts)
    return first_rise < last_fall


def _split_at_maxima(edges: list[_RawEdge], next_id: int, prominence: float
                     ) -> tuple[list[_RawEdge], dict[int, FloatArray]]:
    """Split edges at interior local maxima of their distance profile, so each edge has one saddle.

    A maximum must have a topographic prominence of ``prominence`` (see _peaks; on a plateau, its
    middle point is taken). A ring (``loop``) is cut at all its maxima, found on the ring re-started at
    its clearance minimum; an edge from a node back to itself with a single maximum is also cut half
    way round, so that every edge joins two distinct nodes. New nodes are numbered from ``next_id`` on;
    returns the edges and the new nodes' positions.
    """
    vertex_xy: dict[int, FloatArray] = {}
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

    maybe = _may_peak(edges)
    for e, may in zip(edges, maybe.tolist(), strict=True):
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
        peaks = _peaks(d, prominence) if may else []
        if not peaks and e.a != e.b:
            out.append(e)  # nothing to cut (most edges): the edge itself, as cut would rebuild it
            continue
        if e.a == e.b and not peaks:
            peaks = [_halfway(e.points)]
        cut(e.points, e.a, e.b, peaks, e.parabolic)
    return out, vertex_xy


def _point_segment_distances(pts: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distance from each point (N, 2) to its own segment a[i]→b[i] (a point site when a[i] = b[i])."""
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", pts - a, d) / np.where(dd > 0.0, dd, 1.0), 0.0, 1.0)
    return np.hypot(*(pts - (a + t[:, None] * d)).T)


def _pieces(p0: FloatArray, p1: FloatArray, step: FloatArray) -> tuple[FloatArray, NDArray[np.intp]]:
    """Points from p0[i] to p1[i] (both included) spaced ≤ step[i], for all pieces at once.

    Returns the points and the number of points of each piece (like ``_subdivide`` row by row).
    """
    if len(p0) == 0:
        return np.zeros((0, 2)), np.zeros(0, dtype=np.intp)
    n = np.maximum(1, np.ceil(np.hypot(*(p1 - p0).T) / step)).astype(np.intp)
    owner = np.repeat(np.arange(len(n)), n + 1)
    first = np.concatenate(([0], np.cumsum(n + 1)[:-1]))
    frac = (np.arange(owner.size) - first[owner]) / n[owner]
    return p0[owner] + frac[:, None] * (p1 - p0)[owner], n + 1


def _parabola_pieces(focus: FloatArray, sa: FloatArray, sb: FloatArray, p0: FloatArray, p1: FloatArray,
                     max_chord: float, sagitta: float) -> tuple[FloatArray, NDArray[np.intp]]:
    """Polylines of many parabolic GVD arcs at once: (points, number of points per arc).

    Arc i runs from p0[i] to p1[i], equidistant from ``focus[i]`` and segment sa[i]→sb[i]. In the
    directrix frame (u along it, focus height p) it is u ↦ (u, ((u − u_f)² + p²)/(2p)). Steps in u are
    h ≤ √(8·p·sagitta) (the sagitta of a chord is h²/(8p·√(1+w²)) ≤ sagitta, w the slope) and short
    enough that the chord, at the slope of its end farther from the apex, is ≤ max_chord. The apex
    (the arc's clearance minimum) is made a polyline point when the arc passes it, and Boost's exact
    vertices are kept at both ends. All arcs advance one step per round (numpy over the arcs still
    going), so the cost is a few array operations per point of the longest arc.
    """
    if len(focus) == 0:
        return np.zeros((0, 2)), np.zeros(0, dtype=np.intp)
    d = sb - sa
    t = d / np.hypot(d[:, 0], d[:, 1])[:, None]
    nrm = np.column_stack((-t[:, 1], t[:, 0]))
    fa = focus - sa
    nrm *= np.where(fa[:, 0] * nrm[:, 0] + fa[:, 1] * nrm[:, 1] < 0.0, -1.0, 1.0)[:, None]
    p = fa[:, 0] * nrm[:, 0] + fa[:, 1] * nrm[:, 1]
    uf = fa[:, 0] * t[:, 0] + fa[:, 1] * t[:, 1]
    u0 = (p0[:, 0] - sa[:, 0]) * t[:, 0] + (p0[:, 1] - sa[:, 1]) * t[:, 1]
    u1 = (p1[:, 0] - sa[:, 0]) * t[:, 0] + (p1[:, 1] - sa[:, 1]) * t[:, 1]
    flat = p < 1e-9  # focus on the directrix: the arc degenerates to its chord
    ps = np.where(flat, 1.0, p)
    h_sag = np.sqrt(8.0 * ps * sagitta)
    direction = np.where(u1 >= u0, 1.0, -1.0)
    u = u0.copy()
    rec_arc: list[NDArray[np.intp]] = []
    rec_u: list[FloatArray] = []
    live = np.flatnonzero(~flat)
    while live.size:
        dr, uu, uf_l, p_l, u1_l = direction[live], u[live], uf[live], ps[live], u1[live]
        going = (u1_l - uu) * dr > 0
        slope = np.abs(uu - uf_l) / p_l
        h = np.minimum(h_sag[live], max_chord / np.sqrt(1.0 + slope * slope))
        slope = np.maximum(slope, np.abs(uu + dr * h - uf_l) / p_l)
        h = np.minimum(h, max_chord / np.sqrt(1.0 + slope * slope))
        nxt = uu + dr * h
        to_apex = ((uf_l - uu) * dr > 1e-12) & ((nxt - uf_l) * dr > 0) & ((u1_l - uf_l) * dr > 1e-12)
        nxt = np.where(to_apex, uf_l, nxt)
        going &= (nxt - u1_l) * dr < -1e-12
        live = live[going]
        rec_arc.append(live)
        rec_u.append(nxt[going])
        u[live] = nxt[going]
    inner_arc = np.concatenate(rec_arc) if rec_arc else np.zeros(0, dtype=np.intp)
    inner_u = np.concatenate(rec_u) if rec_u else np.zeros(0)
    # Per arc: u0, its inner points in the order found (a stable sort by arc keeps it), then u1.
    n_arcs = len(p)
    arc_ids = np.concatenate((np.arange(n_arcs), inner_arc, np.arange(n_arcs)))
    rank = np.concatenate((np.zeros(n_arcs), np.ones(inner_arc.size), np.full(n_arcs, 2.0)))
    values = np.concatenate((u0, inner_u, u1))
    order = np.lexsort((rank, arc_ids))
    arc_ids, values = arc_ids[order], values[order]
    w = ((values - uf[arc_ids]) ** 2 + ps[arc_ids] ** 2) / (2.0 * ps[arc_ids])
    pts = sa[arc_ids] + values[:, None] * t[arc_ids] + w[:, None] * nrm[arc_ids]
    counts = np.bincount(arc_ids, minlength=n_arcs)
    first = np.concatenate(([0], np.cumsum(counts)[:-1]))
    pts[first] = p0
    pts[first + counts - 1] = p1
    return pts, counts


#: The fields ``_candidate_edges`` reads of each Boost edge, in this order.
_EDGE_FIELDS = operator.attrgetter("start", "end", "twin", "cell", "is_primary", "is_linear")


def _candidate_edges(edges: list[pyvoronoi.Edge]) -> tuple[NDArray[np.intp], NDArray[np.intp],
                                                          NDArray[np.intp], NDArray[np.intp],
                                                          NDArray[np.bool_]]:
    """(start, end, cell, twin's cell, linear) of every finite primary edge, once per twin pair: the edge
    of the pair with the lower index, in index order.

    Boost.Polygon's diagram stores each edge next to its twin (2k and 2k + 1). When the even edges'
    twins show exactly that (twin is an involution, so the odd edges' follow), only the even edges'
    fields and the twins' cells of the candidates are read: half the attribute reads (25 ms of 60 at
    10,000 obstacle vertices, issue 17). Any other layout is read in full, with the same result.
    """
    n_e = len(edges)
    even = edges[::2]
    fields = np.fromiter(itertools.chain.from_iterable(map(_EDGE_FIELDS, even)), np.intp,
                         6 * len(even)).reshape(-1, 6)
    if n_e % 2 == 0 and np.array_equal(fields[:, 2], np.arange(1, n_e, 2)):
        start, end, cell = fields[:, 0], fields[:, 1], fields[:, 3]
        cand = np.flatnonzero(fields[:, 4].astype(bool) & (start >= 0) & (end >= 0))
        twins = map(edges.__getitem__, (2 * cand + 1).tolist())
        twin_cell = np.fromiter(map(operator.attrgetter("cell"), twins), np.intp, cand.size)
        return start[cand], end[cand], cell[cand], twin_cell, fields[cand, 5].astype(bool)
    fields = np.fromiter(itertools.chain.from_iterable(map(_EDGE_FIELDS, edges)), np.intp,
                         6 * n_e).reshape(-1, 6)
    start, end, twin, cell = (fields[:, i] for i in range(4))
    cand = np.flatnonzero((np.arange(n_e) < twin) & fields[:, 4].astype(bool) & (start >= 0) & (end >= 0))
    return start[cand], end[cand], cell[cand], cell[twin[cand]], fields[cand, 5].astype(bool)


def _primary_edges(pv: pyvoronoi.Pyvoronoi, vertices: FloatArray, segs: FloatArray, workspace: Workspace,
                   origin: FloatArray, factor: int, max_chord: float, sagitta: float) -> _RawEdges:
    """The finite primary GVD edges in the free space that keep off the walls, discretised, as raw edges.

    Everything is decided on arrays before any edge is discretised: the Boost output is read once,
    sites come from the input segments (a cell's ``site`` indexes them; source category 1/2 is the
    segment's start/end point), spokes (distance ≤ grid rounding at an end) and edges outside the free
    space (tested at one interior point: a GVD edge's interior is at positive distance from every
    wall, so it never crosses one) are dropped, and only the rest are discretised. Zero-length edges
    (cocircular sites) are contracted with a union-find over Boost vertices.
    """
    cand_start, cand_end, ca, cb, cand_linear = _candidate_edges(pv.GetEdges())
    cells = pv.GetCells()
    c_fields = np.fromiter(
        itertools.chain.from_iterable(
            map(operator.attrgetter("contains_point", "site", "source_category"), cells)),
        np.intp, 3 * len(cells)).reshape(-1, 3)
    c_point = c_fields[:, 0].astype(bool)
    c_site = c_fields[:, 1] - pv.CountPoints()
    c_cat = c_fields[:, 2]
    # Each cell's site as a segment (a, b); a point site is the segment's start (1) or end (2), a = b.
    site_a = segs[c_site, 0].copy()
    site_b = segs[c_site, 1].copy()
    site_a[c_point & (c_cat == 2)] = segs[c_site[c_point & (c_cat == 2)], 1]
    site_b[c_point] = site_a[c_point]
    zero = 2.5 / factor  # distance to the walls that counts as touching them (grid rounding)

    parent = list(range(len(vertices)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    p0, p1 = vertices[cand_start], vertices[cand_end]
    short = np.hypot(*(p1 - p0).T) < _SAME_VERTEX_M
    for i, j in zip(cand_start[short].tolist(), cand_end[short].tolist(), strict=True):
        parent[find(i)] = find(j)
    long = ~short
    cand_start, cand_end, p0, p1 = cand_start[long], cand_end[long], p0[long], p1[long]
    ca, cb, cand_linear = ca[long], cb[long], cand_linear[long]
    d0 = _point_segment_distances(p0, site_a[ca], site_b[ca])
    d1 = _point_segment_distances(p1, site_a[ca], site_b[ca])
    keep = np.minimum(d0, d1) > zero  # else a spoke into a concave corner: its clearance reaches 0
    # One interior point per edge: the chord's middle, or on a parabolic arc its point half way along u.
    probe = 0.5 * (p0 + p1)
    curved = ~cand_linear
    focus_cell = np.where(c_point[ca], ca, cb)
    seg_cell = np.where(c_point[ca], cb, ca)
    fa, sa, sb = site_a[focus_cell], site_a[seg_cell], site_b[seg_cell]
    tan = sb - sa
    tan /= np.maximum(np.hypot(*tan.T), 1e-300)[:, None]
    nrm = np.column_stack((-tan[:, 1], tan[:, 0]))
    height = np.einsum("ij,ij->i", fa - sa, nrm)
    nrm *= np.where(height < 0.0, -1.0, 1.0)[:, None]
    height = np.abs(height)
    uf = np.einsum("ij,ij->i", fa - sa, tan)
    um = 0.5 * (np.einsum("ij,ij->i", p0 - sa, tan) + np.einsum("ij,ij->i", p1 - sa, tan))
    safe_h = np.maximum(height, 1e-300)
    on_arc = sa + um[:, None] * tan + (((um - uf) ** 2 + height**2) / (2.0 * safe_h))[:, None] * nrm
    arc_probe = curved & (height >= 1e-9)
    probe[arc_probe] = on_arc[arc_probe]
    keep &= workspace.contains_xy(probe[:, 0] + origin[0], probe[:, 1] + origin[1])

    # Linear edges in pieces: segment-segment bisectors in one piece of chords ≤ max_chord; point-point
    # bisectors (convex distance profile) in two pieces split at the sites' midpoint, with chords also
    # ≤ √(8·half gap·sagitta). Parabolic arcs: ``_parabola_pieces``, all at once.
    lin = np.flatnonzero(keep & ~curved)
    both_points = c_point[ca[lin]] & c_point[cb[lin]]
    q0, q1 = p0[lin], p1[lin]
    step = np.full(lin.size, max_chord)
    mid = 0.5 * (site_a[ca[lin]] + site_a[cb[lin]])
    half_gap = 0.5 * np.hypot(*(site_a[cb[lin]] - site_a[ca[lin]]).T)
    gap = np.maximum(half_gap[both_points], 1e-9)
    step[both_points] = np.minimum(max_chord, np.sqrt(8.0 * gap * sagitta))
    dq = q1 - q0
    length2 = np.einsum("ij,ij->i", dq, dq)
    tm = np.einsum("ij,ij->i", mid - q0, dq) / np.where(length2 > 0.0, length2, 1.0)
    split = both_points & (length2 > 0.0) & (tm > 1e-9) & (tm < 1.0 - 1e-9)
    m_pt = q0 + tm[:, None] * dq
    # Piece list: every linear edge's first piece ends at m_pt when split, then the second piece.
    piece_edge = np.concatenate((np.arange(lin.size), np.flatnonzero(split)))
    piece_p0 = np.concatenate((q0, m_pt[split]))
    piece_p1 = np.concatenate((np.where(split[:, None], m_pt, q1), q1[split]))
    order = np.argsort(piece_edge, kind="stable")
    piece_edge, piece_p0, piece_p1 = piece_edge[order], piece_p0[order], piece_p1[order]
    pts_all, counts = _pieces(piece_p0, piece_p1, step[piece_edge])
    # Drop the repeated junction point where an edge's second piece starts.
    second = np.concatenate(([False], piece_edge[1:] == piece_edge[:-1]))
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    keep_pt = np.ones(len(pts_all), dtype=bool)
    keep_pt[starts[second]] = False
    owner = np.repeat(piece_edge, counts)[keep_pt]
    pts_all = pts_all[keep_pt]
    sites = ca[lin][owner]
    dist_all = _point_segment_distances(pts_all, site_a[sites], site_b[sites])
    lin_rows = np.bincount(owner, minlength=lin.size)

    arcs = np.flatnonzero(keep & curved)
    arc_pts, arc_counts = _parabola_pieces(fa[arcs], sa[arcs], sb[arcs], p0[arcs], p1[arcs], max_chord,
                                           sagitta)
    arc_owner = np.repeat(np.arange(arcs.size), arc_counts)
    arc_d = _point_segment_distances(arc_pts, site_a[ca[arcs]][arc_owner], site_b[ca[arcs]][arc_owner])

    # All polylines in one array: the linear edges' rows, then the arcs'; each edge's first row and count.
    points = np.concatenate((np.column_stack((pts_all, dist_all)), np.column_stack((arc_pts, arc_d))))
    first_row = np.zeros(ca.size, dtype=np.intp)
    rows = np.zeros(ca.size, dtype=np.intp)
    first_row[lin] = np.concatenate(([0], np.cumsum(lin_rows)[:-1]))
    rows[lin] = lin_rows
    first_row[arcs] = len(pts_all) + np.concatenate(([0], np.cumsum(arc_counts)[:-1]))
    rows[arcs] = arc_counts

    kept = np.flatnonzero(keep)
    # Union-find roots for all vertices at once: the parents above, followed to their fixed point.
    roots = np.array(parent, dtype=np.intp)
    while True:
        up = roots[roots]
        if np.array_equal(up, roots):
            break
        roots = up
    return _RawEdges(roots[cand_start[kept]], roots[cand_end[kept]], points, first_row[kept],
                     rows[kept], curved[kept])


def build_roadmap(workspace: Workspace, max_chord_m: float = 0.02, sagitta_m: float = 0.00025) -> Roadmap:
    """The pruned GVD of ``workspace``'s free space, with polylines and clearance profiles per edge."""
    with paused_gc():
        return _build_roadmap(workspace, max_chord_m, sagitta_m)


def _build_roadmap(workspace: Workspace, max_chord_m: float, sagitta_m: float) -> Roadmap:
    if max_chord_m <= 0 or sagitta_m <= 0:
        raise ValueError("max_chord_m and sagitta_m must be positive")
    minx, miny, maxx, maxy = workspace.bounds
    origin = np.array([round((minx + maxx) / 2.0), round((miny + maxy) / 2.0)], dtype=float)
    half_extent = float(np.max(np.abs(np.array([minx, maxx, miny, maxy]) - np.repeat(origin, 2))))
    factor = choose_scaling_factor(half_extent + 1.0)
    segments = _input_segments(workspace, origin, factor)
    pv = pyvoronoi.Pyvoronoi(factor)
    add = pv.AddSegment
    # int64 / int is the correctly rounded quotient, as Python's x / factor: the same doubles.
    for segment in (segments / factor).tolist():
        add(segment)
    pv.Construct()
    boost_vertices = pv.GetVertices()
    vertices = np.fromiter(itertools.chain.from_iterable(map(operator.attrgetter("X", "Y"), boost_vertices)),
                           float, 2 * len(boost_vertices)).reshape(-1, 2)
    raw = _primary_edges(pv, vertices, segments / factor, workspace, origin, factor, max_chord_m, sagitta_m)
    raw = raw.select((raw.a != raw.b) | (raw.count > 2))
    merged = _merge_chains(raw)
    if not merged:
        return _lone_node(workspace, vertices, origin, factor)
    first_new = int(max(raw.a.max(), raw.b.max())) + 1
    merged, new_xy = _split_at_maxima(merged, first_new, _PEAK_PROMINENCE_M)
    kept = sorted({v for m in merged for v in (m.a, m.b)})
    index = {v: k for k, v in enumerate(kept)}
    n_old = int(np.searchsorted(kept, first_new))  # Boost's vertices, then the nodes split off
    nodes = np.concatenate((vertices[np.array(kept[:n_old], dtype=np.intp)].reshape(-1, 2),
                            np.array([new_xy[v] for v in kept[n_old:]], dtype=float).reshape(-1, 2))) + origin
    # All edges at once on their concatenated polylines; each edge keeps views of its rows.
    counts = np.array([len(m.points) for m in merged], dtype=np.intp)
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    ends = starts + counts
    every = np.concatenate([m.points for m in merged])
    ua = np.array([index[m.a] for m in merged], dtype=np.intp)
    vb = np.array([index[m.b] for m in merged], dtype=np.intp)
    # Each node's distance to the (snapped) walls is known from its edges' ends: a close guess for the
    # exact clearance query (Workspace.clearance_within: the same values as Workspace.clearance).
    guess = np.full(len(nodes), np.inf)
    np.minimum.at(guess, ua, every[starts, 2])
    np.minimum.at(guess, vb, every[ends - 1, 2])
    node_clearance = workspace.clearance_within(nodes, guess * (1.0 + 1e-6) + 4.0 / factor)
    pts_all = every[:, :2] + origin
    pts_all[starts], pts_all[ends - 1] = nodes[ua], nodes[vb]
    # On the GVD the nearest wall is the edge's own site, so the site distance is the distance to
    # the walls (of the snapped input: within half a grid step of Workspace.distance).
    clear_all = every[:, 2] - workspace.inflation_m
    steps = np.hypot(*np.diff(pts_all, axis=0).T)
    lowest = np.minimum.reduceat(clear_all, starts)
    low = clear_all <= np.repeat(lowest, counts) + 1e-6  # saddle_index's test, all edges at once
    n_low = np.add.reduceat(low, starts)
    first_low = np.minimum.reduceat(np.where(low, np.arange(len(low)), len(low)), starts) - starts
    out: list[RoadmapEdge] = []
    add = np.add.reduce  # what np.sum calls (the same pairwise sum), without its Python wrapper
    for s0, s1, u, v, lo, one_low, first, m in zip(starts.tolist(), ends.tolist(), ua.tolist(), vb.tolist(),
                                                  lowest.tolist(), (n_low == 1).tolist(), first_low.tolist(),
                                                  merged, strict=True):
        pts, clearance = pts_all[s0:s1], clear_all[s0:s1]
        saddle = first if one_low else saddle_index(pts, clearance)
        out.append(RoadmapEdge(u, v, pts, clearance, float(add(steps[s0 : s1 - 1])), saddle, lo, m.parabolic))
    return Roadmap(nodes, node_clearance, tuple(out), factor)


def _lone_node(workspace: Workspace, vertices: FloatArray, origin: FloatArray, factor: int) -> Roadmap:
    """A roadmap without edges (e.g. a square room, whose GVD is only spokes): its most open vertex."""
    if len(vertices) == 0:
        return Roadmap(np.zeros((0, 2)), np.zeros(0), (), factor)
    pts = vertices + origin
    clearance = workspace.clearance(pts)
    best = int(np.argmax(clearance))
    return Roadmap(pts[best : best + 1].copy(), clearance[best : best + 1].copy(), (), factor)
