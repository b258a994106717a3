"""Plane geometry shared by the planner, the plan file, the executive and the script compiler.

Angle helpers and the plan's segment types (line, arc, turn in place) live here, the one description of
a path that every consumer reads: the planner builds these segments, the plan file stores them, the
executive follows them and the script compiler turns them into OI commands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

Vec = tuple[float, float]
FloatArray = NDArray[np.float64]

_TWO_PI = 2.0 * math.pi


def wrap_angle(angle_rad: float) -> float:
    """The angle wrapped into (−π, π]."""
    a = math.fmod(angle_rad + math.pi, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - math.pi


def angle_between(from_rad: float, to_rad: float) -> float:
    """The signed turn in (−π, π] that takes heading ``from_rad`` to ``to_rad``."""
    return wrap_angle(to_rad - from_rad)


def wrap_angles(angles_rad: ArrayLike) -> FloatArray:
    """``wrap_angle`` for arrays: every angle into [−π, π] (atan2 of its sine and cosine)."""
    a = np.asarray(angles_rad, dtype=float)
    return np.arctan2(np.sin(a), np.cos(a))


@dataclass(frozen=True)
class LineSegment:
    """A straight piece from ``start`` to ``end`` (m)."""

    start: Vec
    end: Vec

    @property
    def length_m(self) -> float:
        return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])

    @property
    def heading_rad(self) -> float:
        return math.atan2(self.end[1] - self.start[1], self.end[0] - self.start[0])

    def point_at(self, s: ArrayLike) -> FloatArray:
        """Points (N, 2) at arc lengths ``s`` from the start."""
        f = np.atleast_1d(np.asarray(s, dtype=float)) / max(self.length_m, 1e-300)
        a, b = np.asarray(self.start), np.asarray(self.end)
        return a[None, :] + f[:, None] * (b - a)[None, :]

    def heading_at(self, s: ArrayLike) -> FloatArray:
        return np.full(np.atleast_1d(np.asarray(s, dtype=float)).shape, self.heading_rad)

    def curvature_at(self, s: ArrayLike) -> FloatArray:
        """Signed curvature (1/m, CCW positive): 0 on a line."""
        return np.zeros(np.atleast_1d(np.asarray(s, dtype=float)).shape)

    def state_at(self, s_m: float) -> tuple[float, float, float, float]:
        """(x, y, heading, curvature) at one arc length ``s_m``: scalar maths, for control loops."""
        (x0, y0), (x1, y1) = self.start, self.end
        length = self.length_m
        f = 0.0 if length <= 0.0 else s_m / length
        return x0 + f * (x1 - x0), y0 + f * (y1 - y0), math.atan2(y1 - y0, x1 - x0), 0.0


@dataclass(frozen=True)
class ArcSegment:
    """A circular arc: ``center``, ``radius_m``, polar angle of its start point, signed sweep (CCW > 0)."""

    center: Vec
    radius_m: float
    start_angle_rad: float
    sweep_rad: float

    @property
    def length_m(self) -> float:
        return self.radius_m * abs(self.sweep_rad)

    @property
    def _sign(self) -> float:
        return 1.0 if self.sweep_rad >= 0.0 else -1.0

    @property
    def start(self) -> Vec:
        p = self.point_at(0.0)[0]
        return (float(p[0]), float(p[1]))

    @property
    def end(self) -> Vec:
        p = self.point_at(self.length_m)[0]
        return (float(p[0]), float(p[1]))

    def _angle(self, s: ArrayLike) -> FloatArray:
        return self.start_angle_rad + self._sign * np.atleast_1d(np.asarray(s, dtype=float)) / self.radius_m

    def point_at(self, s: ArrayLike) -> FloatArray:
        ang = self._angle(s)
        return np.column_stack(
            (self.center[0] + self.radius_m * np.cos(ang), self.center[1] + self.radius_m * np.sin(ang))
        )

    def heading_at(self, s: ArrayLike) -> FloatArray:
        # The tangent is the radius direction turned by +90° (CCW arc) or −90° (CW arc).
        return wrap_angles(self._angle(s) + self._sign * (math.pi / 2.0))

    def curvature_at(self, s: ArrayLike) -> FloatArray:
        return np.full(np.atleast_1d(np.asarray(s, dtype=float)).shape, self._sign / self.radius_m)

    def state_at(self, s_m: float) -> tuple[float, float, float, float]:
        """(x, y, heading, curvature) at one arc length ``s_m``: scalar maths, for control loops."""
        turn = self._sign
        phi = self.start_angle_rad + turn * s_m / self.radius_m
        cx, cy = self.center
        return (
            cx + self.radius_m * math.cos(phi),
            cy + self.radius_m * math.sin(phi),
            wrap_angle(phi + turn * math.pi / 2.0),
            turn / self.radius_m,
        )


@dataclass(frozen=True)
class TurnInPlace:
    """A turn at rest at ``at`` from ``start_heading_rad`` by ``sweep_rad`` (CCW > 0); no length.

    ``heading_at`` gives the heading once the turn is done; ``curvature_at`` is infinite (a spin).
    """

    at: Vec
    start_heading_rad: float
    sweep_rad: float

    @property
    def length_m(self) -> float:
        return 0.0

    @property
    def end_heading_rad(self) -> float:
        return wrap_angle(self.start_heading_rad + self.sweep_rad)

    def point_at(self, s: ArrayLike) -> FloatArray:
        n = np.atleast_1d(np.asarray(s, dtype=float)).shape[0]
        return np.tile(np.asarray(self.at, dtype=float), (n, 1))

    def heading_at(self, s: ArrayLike) -> FloatArray:
        return np.full(np.atleast_1d(np.asarray(s, dtype=float)).shape, self.end_heading_rad)

    def curvature_at(self, s: ArrayLike) -> FloatArray:
        return np.full(
            np.atleast_1d(np.asarray(s, dtype=float)).shape, math.copysign(math.inf, self.sweep_rad)
        )


Segment = Union[LineSegment, ArcSegment, TurnInPlace]  # noqa: UP007 - runtime alias on 3.10
DriveSegment = Union[LineSegment, ArcSegment]  # noqa: UP007


def start_heading(seg: Segment) -> float:
    """The heading at the start of a segment (a turn's heading before it turns)."""
    if isinstance(seg, TurnInPlace):
        return seg.start_heading_rad
    return float(seg.heading_at(0.0)[0])


def end_heading(seg: Segment) -> float:
    """The heading at the end of a segment (a turn's heading once it has turned)."""
    if isinstance(seg, TurnInPlace):
        return seg.end_heading_rad
    return float(seg.heading_at(seg.length_m)[0])
