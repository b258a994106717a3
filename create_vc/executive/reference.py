"""The reference path of a plan: its lines and arcs by arc length s, with the plan's speed v(s).

The executive tracks the plan in space, not in time: a pose is projected on the path to its progress s,
its lateral error (+ = left of the path) and heading error, and the commanded speed is the plan's speed at
that s. Turns in place are zero-length points of the path where the heading changes; the robot must be at
rest there (``stops``). Projection searches a window around the previous s, so it never jumps across the
path where it passes near itself.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from create_vc.errors import InputError
from create_vc.geometry import ArcSegment, DriveSegment, LineSegment, Segment, TurnInPlace, wrap_angle
from create_vc.safety import SafetyModel

if TYPE_CHECKING:
    from create_vc.plan_file import PlanFile

__all__ = ["Piece", "Projection", "ReferencePath", "Turn", "wrap_angle"]

_DENSE_STEP_M = 0.004  # polyline spacing for projection; the chord error on a 0.3 m arc is under 7 µm


@dataclass(frozen=True)
class Piece:
    """One line or arc of the path (a plan segment), starting at progress ``s0_m``."""

    s0_m: float
    segment: DriveSegment

    @property
    def length_m(self) -> float:
        return self.segment.length_m

    @property
    def arc(self) -> ArcSegment | None:
        """The segment if it is an arc, else None."""
        return self.segment if isinstance(self.segment, ArcSegment) else None

    def at(self, sigma_m: float) -> tuple[float, float, float, float]:
        """(x, y, heading, curvature) at distance ``sigma_m`` from the piece's start."""
        return self.segment.state_at(sigma_m)


@dataclass(frozen=True)
class Turn:
    """A turn in place at progress ``s_m``: the robot stops there and turns to ``heading_after_rad``."""

    s_m: float
    heading_before_rad: float
    heading_after_rad: float


@dataclass(frozen=True)
class Projection:
    """A pose seen from the path: progress, signed lateral error (+ left), heading error, the path there."""

    s_m: float
    lateral_error_m: float
    heading_error_rad: float
    x_m: float
    y_m: float
    heading_rad: float
    curvature_per_m: float


def _typed(seg: Segment | Mapping[str, Any], source: str, index: int) -> Segment:
    """A plan segment as its geometry type; plan-file JSON data is read by the plan file's own parser."""
    if isinstance(seg, (LineSegment, ArcSegment, TurnInPlace)):
        return seg
    if isinstance(seg, Mapping):
        from create_vc.plan_file import segment_from_dict

        return segment_from_dict(seg, source, f"segments[{index}]")
    raise InputError(f"{source}: segments[{index}]: expected a line, arc or turn, got {type(seg).__name__}")


class ReferencePath:
    """Lines and arcs laid end to end by arc length, the plan's speed by progress, and the turns in place."""

    def __init__(
        self,
        segments: Iterable[Segment | Mapping[str, Any]],
        samples: NDArray[np.float64] | Sequence[Sequence[float]],
        source: str = "plan",
    ) -> None:
        """The path of ``segments`` (geometry types, or plan-file JSON data) with the speed of ``samples``."""
        self.source = source
        #: The safety model the plan was certified under (plan file ``safety``), when it came from a plan:
        #: the executive's monitor enforces it (issue 13).
        self.safety: SafetyModel | None = None
        pieces: list[Piece] = []
        turns: list[Turn] = []
        s = 0.0
        for i, raw in enumerate(segments):
            seg = _typed(raw, source, i)
            if isinstance(seg, TurnInPlace):
                turns.append(Turn(s, wrap_angle(seg.start_heading_rad), seg.end_heading_rad))
                continue
            if isinstance(seg, ArcSegment) and not (seg.radius_m > 0.0 and math.isfinite(seg.sweep_rad)):
                raise InputError(f"{source}: segments[{i}]: arc radius must be > 0 and sweep finite")
            if seg.length_m > 1e-9:
                pieces.append(Piece(s, seg))
                s += seg.length_m
        self.pieces: tuple[Piece, ...] = tuple(pieces)
        self.turns: tuple[Turn, ...] = tuple(turns)
        self.length_m = s
        self._piece_s0 = np.array([p.s0_m for p in pieces]) if pieces else np.zeros(1)
        self._build_dense()
        self._build_speed(np.asarray(samples, dtype=float))

    @classmethod
    def from_plan(cls, plan: PlanFile) -> ReferencePath:
        """The reference path of a loaded plan file: its typed segments and its timed samples."""
        ref = cls(plan.segments, plan.samples, plan.source)
        ref.safety = plan.safety
        return ref

    @classmethod
    def from_plan_dict(cls, plan: Mapping[str, Any], source: str = "plan") -> ReferencePath:
        """The reference path of a plan in its JSON form (segments, samples, the safety model if given)."""
        try:
            ref = cls(plan["segments"], plan["samples"], source)
        except KeyError as error:
            raise InputError(f"{source}: missing key {error}; re-plan the mission") from None
        if "safety" in plan:
            ref.safety = SafetyModel.from_dict(plan["safety"], f"{source}: safety")
        return ref

    # --- geometry -----------------------------------------------------------------------------------------

    def _build_dense(self) -> None:
        s_list, x_list, y_list = [], [], []
        for p in self.pieces:
            n = max(1, math.ceil(p.length_m / _DENSE_STEP_M))
            for k in range(n):
                sigma = p.length_m * k / n
                x, y, _, _ = p.at(sigma)
                s_list.append(p.s0_m + sigma)
                x_list.append(x)
                y_list.append(y)
        if self.pieces:
            x, y, _, _ = self.pieces[-1].at(self.pieces[-1].length_m)
            s_list.append(self.length_m)
            x_list.append(x)
            y_list.append(y)
        self._s = np.array(s_list)
        self._xy = np.column_stack([x_list, y_list]) if s_list else np.zeros((0, 2))

    def at(self, s_m: float) -> tuple[float, float, float, float]:
        """(x, y, heading, curvature) of the path at progress ``s_m`` (clamped to [0, length])."""
        if not self.pieces:
            raise InputError(f"{self.source}: the path has no line or arc to follow")
        s = min(max(s_m, 0.0), self.length_m)
        i = int(np.searchsorted(self._piece_s0, s, side="right")) - 1
        i = min(max(i, 0), len(self.pieces) - 1)
        p = self.pieces[i]
        return p.at(min(s - p.s0_m, p.length_m))

    def mean_curvature(self, s0_m: float, s1_m: float) -> float:
        """Mean curvature over [s0, s1] (clamped to the path): the heading change divided by the length."""
        s0, s1 = max(min(s0_m, s1_m), 0.0), min(max(s0_m, s1_m), self.length_m)
        if s1 - s0 < 1e-9:
            return self.at(s0)[3]
        i0 = max(int(np.searchsorted(self._piece_s0, s0, side="right")) - 1, 0)
        total = 0.0
        for p in self.pieces[i0:]:
            if p.s0_m >= s1:
                break
            arc = p.arc
            if arc is not None:
                overlap = min(s1, p.s0_m + p.length_m) - max(s0, p.s0_m)
                if overlap > 0.0:
                    total += math.copysign(overlap / arc.radius_m, arc.sweep_rad)
        return total / (s1 - s0)

    def project(
        self,
        x_m: float,
        y_m: float,
        heading_rad: float,
        s_prev_m: float,
        back_m: float = 0.05,
        ahead_m: float = 0.25,
        s_min_m: float = 0.0,
        s_max_m: float | None = None,
    ) -> Projection:
        """Project a pose on the path within [s_prev − back, s_prev + ahead] ∩ [s_min, s_max]."""
        s_hi = self.length_m if s_max_m is None else min(s_max_m, self.length_m)
        lo_s = max(s_min_m, s_prev_m - back_m)
        hi_s = min(s_hi, s_prev_m + ahead_m)
        i0 = max(int(np.searchsorted(self._s, lo_s, side="right")) - 1, 0)
        i1 = min(int(np.searchsorted(self._s, hi_s, side="left")) + 1, len(self._s))
        a = self._xy[i0 : i1 - 1]
        b = self._xy[i0 + 1 : i1]
        if len(a) == 0:
            s = min(max(s_prev_m, lo_s), hi_s)
        else:
            d = b - a
            seg_len2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-18)
            p = np.array([x_m, y_m])
            t = np.clip(np.einsum("ij,ij->i", p - a, d) / seg_len2, 0.0, 1.0)
            foot = a + t[:, None] * d
            dist2 = np.einsum("ij,ij->i", p - foot, p - foot)
            k = int(np.argmin(dist2))
            s = float(self._s[i0 + k] + t[k] * (self._s[i0 + k + 1] - self._s[i0 + k]))
            s = min(max(s, lo_s), hi_s)
        px, py, ph, kappa = self.at(s)
        # Signed lateral error: the offset's component along the path's left normal.
        lateral = -math.sin(ph) * (x_m - px) + math.cos(ph) * (y_m - py)
        return Projection(s, lateral, wrap_angle(heading_rad - ph), px, py, ph, kappa)

    # --- speed ---------------------------------------------------------------------------------------------

    def _build_speed(self, samples: NDArray[np.float64]) -> None:
        if samples.ndim != 2 or samples.shape[1] != 5 or len(samples) < 2 or not np.all(np.isfinite(samples)):
            raise InputError(
                f"{self.source}: samples must be a list of at least 2 finite [t, x, y, heading, v]"
            )
        # Progress of each sample: project them in order, each from the previous one's s, so the plan's own
        # speeds are found by the same projection the loop uses.
        s_samples = np.empty(len(samples))
        s = 0.0
        for i, (_, x, y, h, _) in enumerate(samples):
            if self.pieces:
                s = self.project(float(x), float(y), float(h), s, back_m=0.0, ahead_m=0.5).s_m
            s_samples[i] = s
        self._speed_s = np.maximum.accumulate(s_samples)
        self._speed_v = np.abs(samples[:, 4])
        self._speed_t = samples[:, 0]
        self.travel_time_s = float(samples[-1, 0] - samples[0, 0])

    def set_wheel_limit(
        self, wheel_max_mps: float, half_track_m: float, decel_mps2: float, headroom_mps: float = 0.0
    ) -> None:
        """Cap the speed profile where a curve needs an outer wheel above ``wheel_max_mps``, braking into it.

        On an arc of curvature κ the outer wheel turns at v(1 + |κ|·b/2); the firmware clamps each wheel to
        0.5 m/s, which would bend the path. The cap v_w(s) = (wheel_max - headroom)/(1 + |κ(s)|·b/2) gets a
        backward pass at ``decel_mps2`` so the robot is already slow enough when it reaches the curve. The
        headroom (outer-wheel speed left for the steering correction) is kept on arcs only: on a straight
        the step's own cap on the commanded curvature (controller.sent_speed) leaves what a correction
        needs, and a flat headroom cost 6 % of a 0.5 m/s plan on every straight (issue 13, cluster_ii).
        """
        if not len(self._s):
            return
        kappa = np.zeros(len(self._s))
        for p in self.pieces:
            arc = p.arc
            if arc is not None:
                # both ends inclusive, so a dense point at a joint sees the sharper side
                mask = (self._s >= p.s0_m - 1e-9) & (self._s <= p.s0_m + p.length_m + 1e-9)
                kappa[mask] = np.maximum(kappa[mask], 1.0 / arc.radius_m)
        cap = (wheel_max_mps - np.where(kappa > 0.0, headroom_mps, 0.0)) / (1.0 + kappa * half_track_m)
        ds = np.diff(self._s)
        for i in range(len(cap) - 2, -1, -1):
            cap[i] = min(cap[i], math.sqrt(cap[i + 1] ** 2 + 2.0 * decel_mps2 * ds[i]))
        self._wheel_cap = cap

    def wheel_cap_at(self, s_m: float) -> float:
        """The wheel-limit speed cap at progress ``s_m`` (inf until set_wheel_limit is called)."""
        cap = getattr(self, "_wheel_cap", None)
        return math.inf if cap is None else float(np.interp(s_m, self._s, cap))

    def speed_at(self, s_m: float) -> float:
        """The plan's speed in m/s at progress ``s_m`` (linear between samples)."""
        return float(np.interp(s_m, self._speed_s, self._speed_v))

    def plan_time_at(self, s_m: float) -> float:
        """The plan's time at progress ``s_m``, for ETAs and for plotting planned against executed speed."""
        return float(np.interp(s_m, self._speed_s, self._speed_t))

    def start_heading(self) -> float:
        """The heading the robot must have at s = 0: the first turn's start if the plan begins with one."""
        return self.at(0.0)[2]

    def stops(self) -> list[float]:
        """Progress values where the robot must be at rest: each inner turn in place, and the goal."""
        inner = sorted({round(t.s_m, 9) for t in self.turns if 1e-6 < t.s_m < self.length_m - 1e-6})
        return [*inner, self.length_m]

    def heading_after(self, s_m: float) -> float:
        """The path heading right after progress ``s_m`` (the direction to leave a stop in)."""
        return self.at(min(s_m + 1e-6, self.length_m))[2]
