"""The Create 1 wheel gains every recent truncated read allows: a set-membership estimate (issue 13).

A Create 1 read of distance (19) or angle (20) is an integer the firmware truncated toward zero, and with
the remainder dropped at each read (users' reports: create_robot #28, libcreate #22; docs/oi_notes.md
§6 "Create 1 odometry") it says only that the interval's true motion lies in [n, n+1) for n > 0, (n-1, n] for
n < 0 and (-1, 1) for 0. The motion is linear in the two wheel gains (true / commanded travel):
distance = (gL l + gR r) / 2, angle = (gR r - gL l) / axle, l and r the commanded-model travel. So each
read is a slab in the (gL, gR) plane, and the gains lie in the intersection of the slabs: a convex
polygon, clipped here from the gain band's square, one slab after another.

Why not least squares on the interval middles: a uniform unit error shrinks like 1/sqrt(N) that way, and
on a 20 m Create 1 run under a 3 % motor mismatch the fit ended 0.05 % off, which is 0.1 degree of turn
per 3 s angle read that no read corrects (it stays inside the report's interval) and 2 to 3 degrees of
heading by the end (results/bench_execution.md, city_blocks). The slabs' intersection shrinks like 1/N
(the driver varies the read intervals, create1_counters.py, so the slabs' edges spread).

The point estimate: see :meth:`GainSet.solve`.

Robustness: a slab is widened by a tolerance for what the model does not know (the read's exact instant,
a wheel's ramp); a slab that would leave the polygon empty is skipped (its read disagrees with the older
ones: a corrupt reply that passed the plausibility checks, a stall), so one bad read cannot move the
estimate; the polygon never leaves the gain band. Reads older than the memory are forgotten, so a gain
that changes (floor, battery) is followed within a memory. Nominal gains (1, 1) are kept as long as every
slab allows them, so perfect wheels stay exact.
"""

from __future__ import annotations

from collections import deque
from typing import NamedTuple

Point = tuple[float, float]


class Slab(NamedTuple):
    """lo <= row . (gL, gR) <= hi, observed at ``time_s`` (the odometry's wheel-model clock)."""

    row: Point
    lo: float
    hi: float
    time_s: float


def clip(polygon: list[Point], row: Point, bound: float, sign: float) -> list[Point]:
    """The part of a convex polygon where sign * (row . g - bound) <= 0 (Sutherland-Hodgman, one edge)."""
    out: list[Point] = []
    n = len(polygon)
    for i in range(n):
        p, q = polygon[i], polygon[(i + 1) % n]
        fp = sign * (row[0] * p[0] + row[1] * p[1] - bound)
        fq = sign * (row[0] * q[0] + row[1] * q[1] - bound)
        if fp <= 0.0:
            out.append(p)
        if (fp < 0.0 < fq) or (fq < 0.0 < fp):
            t = fp / (fp - fq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def area_centroid(polygon: list[Point]) -> tuple[float, Point]:
    """The polygon's area and centroid (shoelace); a degenerate one gives its vertices' mean."""
    a = cx = cy = 0.0
    n = len(polygon)
    for i in range(n):
        (x0, y0), (x1, y1) = polygon[i], polygon[(i + 1) % n]
        cross = x0 * y1 - x1 * y0
        a += cross
        cx += (x0 + x1) * cross
        cy += (y0 + y1) * cross
    if abs(a) < 1e-18:
        mean = (sum(p[0] for p in polygon) / n, sum(p[1] for p in polygon) / n) if n else (1.0, 1.0)
        return 0.0, mean
    return a / 2.0, (cx / (3.0 * a), cy / (3.0 * a))


def inside(polygon: list[Point], point: Point) -> bool:
    """Whether ``point`` is in the convex polygon (counter-clockwise or clockwise, boundary included)."""
    sign = 0.0
    n = len(polygon)
    for i in range(n):
        (x0, y0), (x1, y1) = polygon[i], polygon[(i + 1) % n]
        cross = (x1 - x0) * (point[1] - y0) - (y1 - y0) * (point[0] - x0)
        if abs(cross) < 1e-15:
            continue
        if sign == 0.0:
            sign = cross
        elif (cross > 0.0) != (sign > 0.0):
            return False
    return True


class GainSet:
    """The recent slabs and the gains they allow: (1, 1) while allowed, else the polygon's centroid."""

    def __init__(self, band: tuple[float, float], memory_s: float) -> None:
        self.band = band
        self.memory_s = memory_s
        self.slabs: deque[Slab] = deque()
        #: Slabs skipped at the last solve because they contradicted the older ones.
        self.skipped = 0
        self.polygon: list[Point] = self._box()

    def _box(self) -> list[Point]:
        lo, hi = self.band
        return [(lo, lo), (hi, lo), (hi, hi), (lo, hi)]

    def add(self, slab: Slab, direction: Point | None = None) -> Point:
        """Record one read's slab, forget the expired ones, and return the gains the rest allow."""
        self.slabs.append(slab)
        while self.slabs and self.slabs[0].time_s < slab.time_s - self.memory_s:
            self.slabs.popleft()
        return self.solve(direction)

    def solve(self, direction: Point | None = None) -> Point:
        """Intersect the slabs oldest first (a newer one that contradicts them is skipped).

        The gains are (1, 1) if the polygon holds them, else its centroid, moved along ``direction`` (if
        given) to the middle of the polygon's extent there. The odometry passes the sum of its recent angle
        intervals' rows, whose headings it re-estimates with these gains: the centroid of a polygon cut
        on one side at a time drifts off-centre along it, and every such drift turned the re-estimated
        heading (city_blocks under a 3 % mismatch, seeds 1-4: worst true braking violation 39 mm with the
        centroid, 1.5 mm centred; issue 13).
        """
        polygon = self._box()
        self.skipped = 0
        for slab in self.slabs:
            clipped = clip(clip(polygon, slab.row, slab.hi, 1.0), slab.row, slab.lo, -1.0)
            if len(clipped) >= 3 and abs(area_centroid(clipped)[0]) > 1e-14:
                polygon = clipped
            else:
                self.skipped += 1
        self.polygon = polygon
        if inside(polygon, (1.0, 1.0)):
            return 1.0, 1.0
        lo, hi = self.band
        gl, gr = area_centroid(polygon)[1]
        if direction is not None:  # centre the heading over the recent history in what the slabs allow
            dd = direction[0] ** 2 + direction[1] ** 2
            if dd > 0.0:
                along = [direction[0] * p[0] + direction[1] * p[1] for p in polygon]
                mid = (min(along) + max(along)) / 2.0
                t = (mid - (direction[0] * gl + direction[1] * gr)) / dd
                gl, gr = gl + t * direction[0], gr + t * direction[1]
        return min(hi, max(lo, gl)), min(hi, max(lo, gr))
