"""The safety model: one named set of braking parameters every safety decision uses.

A plan is certified under one ``SafetyModel`` and records it; the planner's limit curve, its certificate
and (later) the executive's monitor, the script compiler and the run summary read the same numbers, so
the certified plan is what the executive enforces. The model says, at speed v after driving s metres:

- braking distance d(v) = v'²/(2·decel) + (reaction + latency)·v' with v' = v + speed reserve (v > 0;
  d(0) = 0: a robot commanded to rest is at rest);
- localization margin m(s) = m0 + k·s: how much closer to an obstacle the true pose may be than the
  estimate after s metres driven;
- the braking constraint c(q(s)) − m(s) ≥ d(v), so the limit curve is v = d⁻¹(c(q(s)) − m(s)).

The math of d and d⁻¹ is create_vc.braking's; this module adds the latency, reserve and margin terms.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from create_vc.braking import braking_distance, stoppable_speed
from create_vc.errors import InputError
from create_vc.mission import Robot
from firmware_protocol.robot_spec import robot_spec

FloatArray = NDArray[np.float64]

#: Link latency assumed when none is measured (s): USB serial adapters (FTDI's latency timer) deliver
#: incoming bytes in batches every 16 ms by default, so a sensor frame may reach the host 16 ms late.
DEFAULT_LINK_LATENCY_S = 0.016
#: Localization error at the start (m): the robot is placed at the mission's start pose by hand; 1 cm is
#: what careful placement against floor marks achieves.
DEFAULT_MARGIN_BASE_M = 0.01
#: Growth of the localization error with distance driven (m per m). 1 %: wheel odometry after a wheel
#: diameter/base calibration keeps a systematic heading bias of ~0.2° (0.3 % of s laterally) plus a
#: random heading walk; on the simulator's slip = 0.005 the 2σ lateral drift is ≈ 0.6 % of s at 10 m.
#: Conservative, uncalibrated; a robot profile replaces it with measured values.
DEFAULT_MARGIN_PER_M = 0.01


@dataclass(frozen=True)
class SafetyModel:
    """Braking and localization parameters a plan is certified under (SI units)."""

    decel_mps2: float
    reaction_time_s: float = 0.0
    #: Command latency: a command acts until the next stream frame and reaches the robot over the link.
    latency_s: float = 0.0
    #: Speed the wheels may run above the command (Create 2: half its 28.5 mm/s speed step).
    speed_reserve_mps: float = 0.0
    #: Localization margin m(s) = margin_base_m + margin_per_m · s.
    margin_base_m: float = 0.0
    margin_per_m: float = 0.0
    #: "robot" (the Create's model) or "paper" (Manor & Rimon: reaction time only, perfect localization).
    name: str = "robot"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.decel_mps2) and self.decel_mps2 > 0.0):
            raise InputError(f"safety model: decel must be positive, got {self.decel_mps2}")
        for key in ("reaction_time_s", "latency_s", "speed_reserve_mps", "margin_base_m", "margin_per_m"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0.0):
                raise InputError(f"safety model: {key} must be finite and ≥ 0, got {value}")

    # ----------------------------------------------------------------------------- constructors

    @classmethod
    def for_robot(cls, robot: Robot, link_latency_s: float = DEFAULT_LINK_LATENCY_S) -> SafetyModel:
        """The robot's default model: mission reaction time, stream period + link latency, the model's
        speed reserve (half the Create 2 speed step; 0 on a Create 1) and the default margin m(s)."""
        spec = robot_spec(robot.model)
        return cls(
            decel_mps2=robot.decel_mps2,
            reaction_time_s=robot.reaction_time_s,
            latency_s=spec.stream_period_s + link_latency_s,
            speed_reserve_mps=spec.speed_step_mps / 2.0,
            margin_base_m=DEFAULT_MARGIN_BASE_M,
            margin_per_m=DEFAULT_MARGIN_PER_M,
            name="robot",
        )

    @classmethod
    def paper(cls, robot: Robot) -> SafetyModel:
        """The paper's model: d(v) = v²/(2·decel) + reaction·v, no latency, no reserve, no margin."""
        return cls(decel_mps2=robot.decel_mps2, reaction_time_s=robot.reaction_time_s, name="paper")

    # ----------------------------------------------------------------------------------- the math

    def link_allowance_s(self, stream_period_s: float) -> float:
        """The link round trip (s) this model allows: its latency less one stream period. The round trip
        of a query (out to the robot and back) bounds the delay from a frame's state to the command
        acting on the robot."""
        return self.latency_s - stream_period_s

    def link_shortfall_s(self, stream_period_s: float, round_trip_s: float | None) -> float:
        """How much (s) a link's measured round trip exceeds ``link_allowance_s`` (0 if within it,
        unmeasured, or the model ignores latency, as the paper's does)."""
        if round_trip_s is None or self.latency_s == 0.0:
            return 0.0
        return max(round_trip_s - self.link_allowance_s(stream_period_s), 0.0)

    @property
    def delay_s(self) -> float:
        """Time the robot keeps its speed before braking: reaction time plus command latency."""
        return self.reaction_time_s + self.latency_s

    def braking_distance(self, speed_mps: ArrayLike) -> FloatArray:
        """d(v) in m: stopping distance from commanded speed v with the delays and the speed reserve."""
        v = np.abs(np.asarray(speed_mps, dtype=float))
        d = braking_distance(v + self.speed_reserve_mps, self.decel_mps2, self.delay_s)
        return np.where(v > 0.0, d, 0.0)

    def stoppable_speed(self, clearance_m: ArrayLike) -> FloatArray:
        """d⁻¹(c): the highest commanded speed whose braking distance fits in ``clearance_m`` (≥ 0)."""
        v = stoppable_speed(clearance_m, self.decel_mps2, self.delay_s) - self.speed_reserve_mps
        return np.maximum(v, 0.0)

    def localization_margin(self, driven_m: ArrayLike) -> FloatArray:
        """m(s) in m after driving ``driven_m``."""
        return self.margin_base_m + self.margin_per_m * np.maximum(np.asarray(driven_m, dtype=float), 0.0)

    def speed_limit(self, clearance_m: ArrayLike, driven_m: ArrayLike) -> FloatArray:
        """The limit curve v = d⁻¹(c − m(s)) at clearance c after ``driven_m`` driven."""
        c = np.asarray(clearance_m, dtype=float)
        return self.stoppable_speed(c - self.localization_margin(driven_m))

    def braking_margin(self, clearance_m: ArrayLike, driven_m: ArrayLike, speed_mps: ArrayLike) -> FloatArray:
        """c − m(s) − d(v): ≥ 0 where the robot can stop before the obstacle at any pose it may truly be."""
        c = np.asarray(clearance_m, dtype=float)
        return c - self.localization_margin(driven_m) - self.braking_distance(speed_mps)

    def describe(self) -> str:
        """One line naming every parameter, for summaries and reports."""
        return (
            f"{self.name}: reaction {self.reaction_time_s:.3f} s + latency {self.latency_s:.3f} s, "
            f"speed reserve {self.speed_reserve_mps * 1000:.1f} mm/s, "
            f"m(s) = {self.margin_base_m * 1000:.0f} mm + {self.margin_per_m * 100:.1f} % of s"
        )

    # --------------------------------------------------------------------------------- plan file

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Any, source: str = "safety") -> SafetyModel:
        """Read a model written by ``to_dict``; InputError naming the field on anything else."""
        if not isinstance(data, dict):
            raise InputError(f"{source}: the safety model must be a mapping")
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(data) - known)
        if unknown:
            raise InputError(f"{source}: unknown safety model field {unknown[0]!r}")
        if "decel_mps2" not in data:
            raise InputError(f"{source}: the safety model has no decel_mps2")
        values: dict[str, Any] = {}
        for key, value in data.items():
            if key == "name":
                if not isinstance(value, str):
                    raise InputError(f"{source}.name: must be a string")
                values[key] = value
            elif isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"{source}.{key}: must be a number")
            else:
                values[key] = float(value)
        try:
            return cls(**values)
        except InputError as error:
            raise InputError(f"{source}: {error}") from None


def resolve_safety(robot: Robot, safety: SafetyModel | None) -> SafetyModel:
    """``safety`` if given, else the paper's model of ``robot`` (what code without a model always used)."""
    return safety if safety is not None else SafetyModel.paper(robot)
