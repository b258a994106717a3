"""The robot's workspace: free space of the room, and clearance and safe-speed queries for a disc robot.

The robot is a disc, so its c-obstacles are the obstacles grown by its radius; rather than building
them, every query works with the distance to the nearest wall or obstacle edge and subtracts the radius
(and the safety margin): ``clearance = distance − radius − safety_margin``. The safe speed limit is
v_lim(q) = min(max_speed, d⁻¹(clearance(q))) with d(v) from create_vc.braking (docs/design.md §4).

Distances are signed: positive in the free space, negative inside an obstacle or outside the boundary.
Vectorized queries use shapely.distance against the prepared wall geometry, which is fastest up to about
2000 wall segments; beyond, an STRtree of the segments gives each point's nearest segment (exact, and
4x faster at 10,000 segments).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from create_vc.braking import braking_distance, stoppable_speed
from create_vc.mission import Mission, Robot, World

FloatArray = NDArray[np.float64]


def _ring_segments(geometry: shapely.Geometry) -> FloatArray:
    """Every edge of the rings of a polygonal geometry, (S, 2, 2), in the order of ``_rings``."""
    rings = shapely.get_rings(shapely.get_parts(geometry))
    coords, ring = shapely.get_coordinates(rings, return_index=True)
    same = ring[:-1] == ring[1:]
    return np.stack([coords[:-1][same], coords[1:][same]], axis=1).astype(float).reshape(-1, 2, 2)


def _polygons(rings: tuple[tuple[tuple[float, float], ...], ...]) -> list[shapely.Polygon]:
    """``[shapely.Polygon(r) for r in rings]``, built in one call per vertex count (10x faster)."""
    out = np.empty(len(rings), dtype=object)
    by_count: dict[int, list[int]] = {}
    for i, r in enumerate(rings):
        by_count.setdefault(len(r), []).append(i)
    for count, members in by_count.items():
        if count < 3:  # let shapely raise its usual error
            out[members] = [shapely.Polygon(rings[i]) for i in members]
            continue
        out[members] = shapely.polygons(np.array([rings[i] for i in members], dtype=float))
    return list(out)


#: Above this many wall segments, distance queries go through an STRtree of the segments. On 5000
#: points: shapely.distance against the prepared walls 1.2 ms (8 segments), 14 ms (1000), 35 ms (3000),
#: 102 ms (10,000); the tree's nearest query about 20-25 ms at any size.
_TREE_MIN_SEGMENTS = 2000


def _merge_obstacles(polygons: list[shapely.Polygon]) -> shapely.Geometry:
    """The union of the obstacles; a plain MultiPolygon when none touch or overlap (the union is the
    costly part: 134 ms for 1800 disjoint polygons, against 4 ms to find that none intersect)."""
    if not polygons:
        return shapely.unary_union(polygons)
    tree = shapely.STRtree(polygons)
    pairs = tree.query(polygons, predicate="intersects")
    if np.any(pairs[0] != pairs[1]):
        return shapely.unary_union(polygons)
    return shapely.MultiPolygon(polygons)


class Workspace:
    """Free space of one world for one robot, with fast signed-distance and clearance queries."""

    def __init__(self, world: World, robot: Robot) -> None:
        self.world = world
        self.robot = robot
        boundary = shapely.Polygon(world.boundary)
        polygons = _polygons(world.obstacles)
        merged = _merge_obstacles(polygons)
        # Touching or overlapping obstacles are merged here; one obstacle per connected blob.
        self.obstacles: tuple[shapely.Polygon, ...] = tuple(
            p for p in shapely.get_parts(merged) if isinstance(p, shapely.Polygon) and not p.is_empty
        )
        free = boundary.difference(merged) if self.obstacles else boundary
        self.free_space: shapely.Geometry = shapely.normalize(free)
        self.walls: shapely.Geometry = shapely.boundary(self.free_space)
        shapely.prepare(self.free_space)
        shapely.prepare(self.walls)
        self._segments: FloatArray = _ring_segments(self.free_space)  # (S, 2, 2): every wall segment
        # Membership in the free space's interior: inside the boundary and touching no obstacle. Same
        # answer as contains_xy(free_space), but GEOS's point-in-polygon on a polygon with thousands of
        # holes walks every hole edge crossing the point's row (0.2 s per 30,000 points in a long hall).
        # Only worth it with many walls: on small worlds the single contains_xy is cheaper.
        self._outer = shapely.Polygon(world.boundary)
        shapely.prepare(self._outer)
        many_walls = len(self._segments) > _TREE_MIN_SEGMENTS
        self._obstacle_tree = shapely.STRtree(self.obstacles) if self.obstacles and many_walls else None
        # Many walls: a tree of the segments answers nearest-segment queries in O(log S) per point.
        many = len(self._segments) > _TREE_MIN_SEGMENTS
        self._tree = shapely.STRtree(shapely.linestrings(self._segments)) if many else None

    @classmethod
    def from_mission(cls, mission: Mission) -> Workspace:
        return cls(mission.world, mission.robot)

    @cached_property
    def bounds(self) -> tuple[float, float, float, float]:
        """(minx, miny, maxx, maxy) of the boundary, in m."""
        minx, miny, maxx, maxy = shapely.Polygon(self.world.boundary).bounds
        return (float(minx), float(miny), float(maxx), float(maxy))

    @cached_property
    def c_free_space(self) -> shapely.Geometry:
        """Where the robot's centre may be: the free space shrunk by radius + margin (the c-obstacles'
        complement); empty where the robot fits nowhere. For plots and membership tests."""
        return shapely.normalize(self.free_space.buffer(-self.inflation_m, quad_segs=16))

    @property
    def wall_segments(self) -> FloatArray:
        """All wall and obstacle edges of the free space as an (S, 2, 2) array (copy)."""
        return self._segments.copy()

    @property
    def segment_tree(self) -> shapely.STRtree | None:
        """The STRtree of ``wall_segments`` as linestrings, in that order, when the workspace has one
        (more than _TREE_MIN_SEGMENTS segments), else None; PathClearance shares it."""
        return self._tree

    @property
    def inflation_m(self) -> float:
        """What clearance subtracts from the distance: robot radius plus safety margin."""
        return self.robot.radius_m + self.robot.safety_margin_m

    # ---- point queries ---------------------------------------------------------------------------

    def _unsigned_distance(self, pts: FloatArray) -> FloatArray:
        """Euclidean distance from each point (N, 2) to the nearest wall segment."""
        if self._tree is None or len(pts) == 0:
            return np.asarray(shapely.distance(self.walls, shapely.points(pts)), dtype=float).reshape(-1)
        _, dist = self._tree.query_nearest(shapely.points(pts), return_distance=True, all_matches=False)
        return np.asarray(dist, dtype=float)

    def _unsigned_distance_within(self, pts: FloatArray, bound_m: FloatArray) -> FloatArray:
        """``_unsigned_distance(pts)``, the same floats, given a guess ``bound_m`` of each distance.

        The tree's nearest query returns the least GEOS distance (GEOSDistance) from the point to a
        segment; here the segments whose boxes meet the square of half side bound_m[i] around point i
        are measured with the same GEOS distance and the least is kept. Every segment within bound_m[i]
        is in that square, so a least distance ≤ bound_m[i] is the nearest one; points whose guess was
        too small (no candidate, or a least distance above it) get the nearest query. At 10,000
        obstacle vertices this is 2-3x faster than the nearest query (issue 17).
        """
        if self._tree is None or len(pts) == 0:
            return self._unsigned_distance(pts)
        r = np.asarray(bound_m, dtype=float)
        x, y = pts[:, 0], pts[:, 1]
        point, seg = self._tree.query(shapely.box(x - r, y - r, x + r, y + r))
        if point.size and np.any(point[1:] < point[:-1]):  # grouped by point (shapely's order), to be sure
            order = np.argsort(point, kind="stable")
            point, seg = point[order], seg[order]
        out = np.full(len(pts), np.inf)
        if point.size:
            d = shapely.distance(shapely.points(pts)[point], self._tree.geometries[seg])
            first = np.flatnonzero(np.concatenate(([True], point[1:] != point[:-1])))
            out[point[first]] = np.minimum.reduceat(d, first)
        again = np.flatnonzero(~(out <= r))
        if again.size:
            out[again] = self._unsigned_distance(pts[again])
        return out

    def clearance_within(self, points: ArrayLike, bound_m: ArrayLike) -> FloatArray:
        """``clearance(points)`` (N, 2), the same floats, faster when ``bound_m`` (N,) is about each
        point's distance to the walls or a little more (see _unsigned_distance_within)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        dist = self._unsigned_distance_within(pts, np.asarray(bound_m, dtype=float).reshape(-1))
        inside = self.contains_xy(pts[:, 0], pts[:, 1])
        return np.where(inside, dist, -dist) - self.inflation_m

    def contains_xy(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.bool_]:
        """Whether each point (x[i], y[i]) is in the interior of the free space (as shapely.contains_xy)."""
        xs, ys = np.asarray(x, dtype=float).reshape(-1), np.asarray(y, dtype=float).reshape(-1)
        if self._obstacle_tree is None:
            return np.asarray(shapely.contains_xy(self.free_space, xs, ys), dtype=bool)
        inside = np.asarray(shapely.contains_xy(self._outer, xs, ys), dtype=bool)
        if inside.any():
            where = np.flatnonzero(inside)
            hits = self._obstacle_tree.query(shapely.points(xs[where], ys[where]), predicate="intersects")[0]
            inside[where[hits]] = False
        return inside

    def distance(self, points: ArrayLike) -> FloatArray:
        """Signed distance in m from each point to the nearest wall or obstacle edge.

        ``points`` is (2,) or (N, 2); the result is () or (N,). Negative outside the free space.
        """
        pts = np.asarray(points, dtype=float)
        single = pts.ndim == 1
        pts2 = pts.reshape(-1, 2)
        dist = self._unsigned_distance(pts2)
        inside = self.contains_xy(pts2[:, 0], pts2[:, 1])
        signed = np.where(inside, dist, -dist)
        return signed[0] if single else signed

    def clearance(self, points: ArrayLike) -> FloatArray:
        """Robot clearance in m: signed distance − radius − safety margin (negative: collision)."""
        return self.distance(points) - self.inflation_m

    def clearance_at(self, x: float, y: float) -> float:
        return float(self.clearance(np.array([x, y])))

    def speed_limit(self, points: ArrayLike) -> FloatArray:
        """Safe speed limit v_lim in m/s: min(max_speed, d⁻¹(clearance)); 0 where clearance ≤ 0."""
        c = self.clearance(points)
        v = stoppable_speed(c, self.robot.decel_mps2, self.robot.reaction_time_s)
        return np.where(c > 0.0, np.minimum(v, self.robot.max_speed_mps), 0.0)

    def speed_limit_for_clearance(self, clearance_m: ArrayLike) -> FloatArray:
        """v_lim for given clearances (no geometry query): min(max_speed, d⁻¹(c)), 0 where c ≤ 0."""
        c = np.asarray(clearance_m, dtype=float)
        v = stoppable_speed(c, self.robot.decel_mps2, self.robot.reaction_time_s)
        return np.where(c > 0.0, np.minimum(v, self.robot.max_speed_mps), 0.0)

    def braking_distance(self, speed: ArrayLike) -> FloatArray:
        """Braking distance d(v) in m for this robot's deceleration and reaction time."""
        return braking_distance(speed, self.robot.decel_mps2, self.robot.reaction_time_s)

    # ---- segment queries -------------------------------------------------------------------------

    def segment_clearance(self, a: ArrayLike, b: ArrayLike) -> float:
        """Minimum robot clearance in m over the straight segment ab (exact while ab is in free space).

        When ab leaves the free space the value is negative; it is then the minimum over the
        outside pieces sampled every 5 mm (a penetration depth estimate, always < 0).
        """
        pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if np.allclose(pa, pb):
            return float(self.clearance(pa))
        line = shapely.LineString([pa, pb])
        if self.free_space.covers(line):
            return float(shapely.distance(self.walls, line)) - self.inflation_m
        outside = line.difference(self.free_space)
        chunks = [np.stack([pa, pb])]
        for part in shapely.get_parts(outside):
            if part.is_empty:
                continue
            n = max(2, int(np.ceil(part.length / 0.005)) + 1)
            fractions = np.linspace(0.0, 1.0, n)
            samples = shapely.line_interpolate_point(part, fractions, normalized=True)
            chunks.append(shapely.get_coordinates(samples))
        coords = np.concatenate(chunks, axis=0)
        depth = float(np.min(self.distance(coords)))
        return min(depth, -1e-9) - self.inflation_m

    def is_free_segment(self, a: ArrayLike, b: ArrayLike) -> bool:
        """True when the robot's disc swept along ab stays in the free space (clearance ≥ 0)."""
        return self.segment_clearance(a, b) >= 0.0
