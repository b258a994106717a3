"""Fast exact clearance along paths: the trajectory builder's query engine over a Workspace's walls.

Workspace.clearance measures each point against the whole wall geometry. Points along a path come in
spatially coherent runs, so this field takes them in chunks: the exact distance d0 at a chunk's centre
(STRtree nearest) bounds where every chunk point's nearest wall can be (within d0 + 2·half-diagonal of
the centre, by the triangle inequality), and a brute-force point-to-segment distance over the few
segments in that box gives the exact minimum. Same value as Workspace.clearance (tests compare them);
the sign comes from the same free-space test.
"""

from __future__ import annotations

import math
from collections.abc import Hashable
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from create_vc.planner.workspace import Workspace

FloatArray = NDArray[np.float64]

_CHUNK = 32
#: Chunk size for the points of chunks too wide at _CHUNK (sparse probes: corner arcs of a whole route).
_FINE_CHUNK = 8
#: Chunks whose points spread wider than this (m, half-diagonal) use per-point tree queries.
_MAX_HALF_DIAG_M = 0.6
#: Chunks with more candidate segments than this (far from every wall) use per-point tree queries.
_MAX_CANDIDATES = 256


def point_segment_sq_distance(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Squared distances (N, S) from points p (N, 2) to segments a→b (S, 2), on x and y planes (no
    einsum: 2x faster on the (64, ≤256) blocks the path queries use)."""
    dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    dd = dx * dx + dy * dy
    dd = np.where(dd > 0.0, dd, 1.0)
    wx = p[:, 0, None] - a[None, :, 0]
    wy = p[:, 1, None] - a[None, :, 1]
    t = np.clip((wx * dx + wy * dy) / dd, 0.0, 1.0)
    ex = wx - t * dx
    ey = wy - t * dy
    return ex * ex + ey * ey


def _point_segment_distance(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distances (N, S) from points p (N, 2) to segments a→b (S, 2)."""
    return np.sqrt(point_segment_sq_distance(p, a, b))


class PathClearance:
    """Clearance (distance − radius − margin, negative outside the free space) of a Workspace, fast."""

    def __init__(self, workspace: Workspace) -> None:
        self.workspace = workspace
        segs: FloatArray = np.asarray(workspace.wall_segments, dtype=np.float64)
        self._a: FloatArray = segs[:, 0, :]
        self._b: FloatArray = segs[:, 1, :]
        shared = getattr(workspace, "segment_tree", None)  # the same linestrings in the same order
        self._tree = shared if shared is not None else shapely.STRtree(shapely.linestrings(segs))
        self._inflation = float(workspace.inflation_m)
        self._segment_cache: dict[bytes, float] = {}
        self._end_cache: dict[bytes, tuple[bool, float]] = {}
        #: Results of pure functions of this field's geometry, by key, shared by every trajectory built
        #: on it (issue 17: the planner realizes up to six routes and shortcuts that share most of their
        #: pieces). Users key their entries with a leading string naming the function.
        self.memo: dict[Hashable, Any] = {}

    def _nearest(self, pts: FloatArray) -> FloatArray:
        _, dist = self._tree.query_nearest(shapely.points(pts), return_distance=True, all_matches=False)
        return np.asarray(dist, dtype=float)

    def _box(self, center: FloatArray, r: float) -> NDArray[np.intp]:
        return np.asarray(
            self._tree.query(shapely.box(center[0] - r, center[1] - r, center[0] + r, center[1] + r))
        )

    def distance(self, points: ArrayLike) -> FloatArray:
        """Unsigned distance (m) from each point (N, 2) to the nearest wall segment.

        All chunks at once (issue 17: one tree call per kind instead of two per chunk), see
        ``_chunk_distances``. Points of chunks that spread too wide (the corner-arc probes of a whole
        route in one call) are chunked again, finer; what is still left uses per-point tree queries.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        out = np.empty(len(pts))
        if len(pts) == 0:
            return out
        left = self._chunk_distances(pts, _CHUNK, out)
        if left.size:
            sub = np.empty(left.size)
            again = self._chunk_distances(pts[left], _FINE_CHUNK, sub)
            out[left] = sub
            left = left[again]
        if left.size:
            out[left] = self._nearest(pts[left])
        return out

    def _chunk_distances(self, pts: FloatArray, size: int, out: FloatArray) -> NDArray[np.intp]:
        """Exact distances of the points in chunks of ``size``, into ``out``; returns the indices of
        the points it left out (their chunk is wider than _MAX_HALF_DIAG_M or has no or more than
        _MAX_CANDIDATES candidates).

        Per chunk: the exact distance d0 of its centre (one nearest query for every chunk) bounds where
        each point's nearest wall can be (within d0 + 2·half-diagonal of the centre: triangle
        inequality); one tree query gives every chunk's candidates in that box; the point-to-segment
        distances of every (chunk, candidate) pair form one (pairs, size) block, reduced to a minimum
        per chunk.
        """
        n = len(pts)
        starts = np.arange(0, n, size)
        lo = np.minimum.reduceat(pts, starts, axis=0)
        hi = np.maximum.reduceat(pts, starts, axis=0)
        center = 0.5 * (lo + hi)
        span = hi - lo
        half_diag = 0.5 * np.hypot(span[:, 0], span[:, 1])
        wide = half_diag > _MAX_HALF_DIAG_M
        narrow = np.flatnonzero(~wide)
        skipped = np.flatnonzero(wide)
        if narrow.size:
            d0 = self._nearest(center[narrow])
            r = d0 + 2.0 * half_diag[narrow] + 1e-9
            cx, cy = center[narrow, 0], center[narrow, 1]
            box_idx, seg_idx = self._tree.query(shapely.box(cx - r, cy - r, cx + r, cy + r))
            count = np.bincount(box_idx, minlength=narrow.size)
            bad = (count == 0) | (count > _MAX_CANDIDATES)
            if bad.any():
                skipped = np.concatenate((skipped, narrow[bad]))
                ok = ~bad[box_idx]
                box_idx, seg_idx = box_idx[ok], seg_idx[ok]
            if box_idx.size:
                order = np.argsort(box_idx, kind="stable")
                box_idx, seg_idx = box_idx[order], seg_idx[order]
                chunk = narrow[box_idx]
                # Rows: one per (chunk, candidate); columns: the chunk's points (the last chunk padded
                # with its own last point, which changes no minimum).
                cols = np.minimum(starts[chunk][:, None] + np.arange(size)[None, :], n - 1)
                a, b = self._a[seg_idx], self._b[seg_idx]
                dx, dy = (b[:, 0] - a[:, 0])[:, None], (b[:, 1] - a[:, 1])[:, None]
                dd = dx * dx + dy * dy
                dd = np.where(dd > 0.0, dd, 1.0)
                wx = pts[cols, 0] - a[:, 0, None]
                wy = pts[cols, 1] - a[:, 1, None]
                t = np.clip((wx * dx + wy * dy) / dd, 0.0, 1.0)
                ex = wx - t * dx
                ey = wy - t * dy
                sq = ex * ex + ey * ey
                first = np.flatnonzero(np.concatenate(([True], chunk[1:] != chunk[:-1])))
                best = np.sqrt(np.minimum.reduceat(sq, first, axis=0))  # sqrt is monotone
                idx = starts[chunk[first]][:, None] + np.arange(size)[None, :]
                valid = idx < n
                out[idx[valid]] = best[valid]
        if skipped.size == 0:
            return skipped
        skipped.sort()
        return np.concatenate([np.arange(starts[c], min(starts[c] + size, n)) for c in skipped.tolist()])

    def clearance(self, points: ArrayLike) -> FloatArray:
        """Robot clearance (m) at each point (N, 2); negative where the point is not in free space."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        dist = self.distance(pts)
        inside = self._inside(pts, dist)
        return np.where(inside, dist, -dist) - self._inflation

    def _inside(self, pts: FloatArray, dist: FloatArray) -> NDArray[np.bool_]:
        """``workspace.contains_xy`` of the points (N, 2), the same answers, asked only of some of them.

        ``dist`` is each point's distance to the walls. The open disc of that radius around a point
        holds no wall, so the next point, if it lies inside the disc (with a margin far above the
        distances' rounding), is on the same side of every wall: in the free space exactly when this
        one is (membership only changes across a wall). Along a path most points are such a
        successor, so the free-space test is asked only of the first point of each run (issue 17).
        """
        if len(pts) < 2:
            return self.workspace.contains_xy(pts[:, 0], pts[:, 1])
        step = np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 1]))
        new_run = np.concatenate(([True], ~(step < dist[:-1] * (1.0 - 1e-9) - 1e-12)))
        first = np.flatnonzero(new_run)
        asked = self.workspace.contains_xy(pts[first, 0], pts[first, 1])
        return asked[np.cumsum(new_run) - 1]

    def segment_clearance(self, a: ArrayLike, b: ArrayLike) -> float:
        """Minimum clearance (m) over the straight segment ab; negative if ab leaves the free space.

        Exact while ab is free: the minimum distance between ab and the nearby wall segments (zero if
        it crosses one). Candidates: the wall nearest to any point of ab lies within d(mid) + |ab| of
        the midpoint. When ab is not free the value is negative (not a penetration depth).
        """
        pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        # Memoized per (a, b): the smoothing's corner fitting and the shortcut candidates ask about the
        # same chords again and again (issue 17); the engine's walls never change.
        key = pa.tobytes() + pb.tobytes()
        value = self._segment_cache.get(key)
        if value is None:
            value = self._segment_clearance(pa, pb)
            self._segment_cache[key] = value
        return value

    def _end_facts(self, p: FloatArray) -> tuple[bool, float]:
        """(in the free space, GEOS distance to the nearest wall) of a chord's end, memoized per point:
        the smoothing and the shortcuts ask about chords from the same polyline vertices again and
        again (issue 17: about half of the ends repeat)."""
        key = p.tobytes()
        facts = self._end_cache.get(key)
        if facts is None:
            inside = bool(self.workspace.contains_xy(p[:1], p[1:2])[0])
            facts = self._end_cache[key] = (inside, float(self._nearest(p[None, :])[0]))
        return facts

    def _segment_clearance(self, pa: FloatArray, pb: FloatArray) -> float:
        # Candidates: every wall within u = max(d(a), d(b)) of ab's bounding box. The nearest wall of
        # each end is among them, and so is every wall that comes closer to ab than min(d(a), d(b))
        # (the minimum over ab is at most that), so the minimum over them is the exact one.
        ends = np.stack([pa, pb])
        (in_a, near_a), (in_b, near_b) = self._end_facts(pa), self._end_facts(pb)
        inside = np.array([in_a, in_b])
        u = max(near_a, near_b) + 1e-9
        lo, hi = np.minimum(pa, pb) - u, np.maximum(pa, pb) + u
        cand = self._tree.query(shapely.box(lo[0], lo[1], hi[0], hi[1]))
        wa, wb = self._a[cand], self._b[cand]
        if cand.size == 0:  # pragma: no cover - the nearest walls are always in the box
            dist_ends = self._nearest(ends)
        else:
            dist_ends = np.sqrt(point_segment_sq_distance(ends, wa, wb).min(axis=1))
        c_ends = np.where(inside, dist_ends, -dist_ends) - self._inflation
        length = math.hypot(*(pb - pa))
        crosses = bool(np.any(_segments_touch(pa, pb, wa, wb))) if cand.size else False
        if crosses or not bool(np.all(inside)):
            return float(min(np.min(c_ends), -self._inflation - 1e-9))
        if length == 0.0:
            return float(c_ends[0])
        d = min(
            float(dist_ends.min()),
            float(_point_segment_distance(np.concatenate((wa, wb)), pa[None, :], pb[None, :]).min()),
        )
        return d - self._inflation


def _segments_touch(pa: FloatArray, pb: FloatArray, wa: FloatArray, wb: FloatArray) -> NDArray[np.bool_]:
    """Whether segment pa→pb intersects or touches each segment wa→wb (S, 2)."""

    def orient(p: FloatArray, q: FloatArray, r: FloatArray) -> FloatArray:
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
            r[..., 0] - p[..., 0]
        )

    o1 = orient(pa, pb, wa)
    o2 = orient(pa, pb, wb)
    o3 = orient(wa, wb, pa)
    o4 = orient(wa, wb, pb)
    proper = (o1 * o2 <= 0.0) & (o3 * o4 <= 0.0)
    # Collinear pieces: (o1 = o2 = 0) passes the test above; require overlapping extents then.
    collinear = (o1 == 0.0) & (o2 == 0.0)
    lo = np.minimum(pa, pb)
    hi = np.maximum(pa, pb)
    wlo = np.minimum(wa, wb)
    whi = np.maximum(wa, wb)
    overlap = np.all((wlo <= hi[None, :]) & (whi >= lo[None, :]), axis=1)
    return np.where(collinear, overlap, proper)
