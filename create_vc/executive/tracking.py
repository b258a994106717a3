"""The path-tracking law: commanded curvature = reference curvature + lateral and heading feedback.

Samson's path-following law for a unicycle (C. Samson, "Control of chained systems: application to path
following and time-varying point-stabilization of mobile robots", IEEE TAC 40(1), 1995; also De Luca,
Oriolo & Samson, "Feedback control of a nonholonomic car-like robot", 1998, §4) written as a curvature:

    κ = κ_ref·cos(θe)/(1 − κ_ref·e) − k_lat·e·sinc(θe) − k_head·θe      (for v > 0)

with e the lateral error (+ left) and θe the heading error. V = k_lat·e²/2 + θe²/2 gives dV/ds = −k_head·θe²
≤ 0, so the errors converge whenever the robot keeps moving. In the distance domain it is linear near the
path, e'' + k_head·e' + k_lat·e = 0, so the gains are set by a natural wavenumber ω (1/m) and a damping ζ:
k_lat = ω², k_head = 2ζω — the response is the same at every speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TrackingGains:
    """Gains of the law, tuned on the imperfect simulator (Create 2 with speed steps, 3 % left motor gain
    the executive is not told about, slip 0.005, 15 ms latency; seed 7, every mission).

    Worst odometry-frame max lateral / final position error over the missions: ω = 3 /m: 2.2 / 1.7 cm;
    4.5: 1.4 / 0.75 cm; 6: 1.2 / 0.5 cm; 8: 1.05 / 0.3 cm (ζ 0.6-0.9 changes little; ζ = 1.3 at ω = 8
    overshoots to 2.3 cm). ω = 6 /m (a lateral offset settles within ~0.5 m of travel) with ζ = 0.9 keeps a
    margin against a real robot's extra latency. The correction is capped so a large error (after a slip)
    is not met with a spin-like turn.
    """

    wavenumber_per_m: float = 6.0
    damping: float = 0.9
    max_correction_per_m: float = 3.0  # |κ − κ_ref| cap, 1/m (radius 0.33 m)
    enabled: bool = True  # False: open loop (the reference curvature only), for benchmarks

    @property
    def k_lat(self) -> float:
        return self.wavenumber_per_m**2

    @property
    def k_head(self) -> float:
        return 2.0 * self.damping * self.wavenumber_per_m


def _sinc(x: float) -> float:
    return 1.0 if abs(x) < 1e-6 else math.sin(x) / x


def curvature_command(
    kappa_ref: float, lateral_error_m: float, heading_error_rad: float, gains: TrackingGains
) -> float:
    """The commanded curvature (1/m, + = left) for forward motion along the path."""
    if not gains.enabled:
        return kappa_ref
    denom = 1.0 - kappa_ref * lateral_error_m
    # Past the centre of curvature (denom ≤ 0) the feedforward term has no meaning; fall back to κ_ref.
    feedforward = kappa_ref * math.cos(heading_error_rad) / denom if denom > 0.2 else kappa_ref
    correction = -gains.k_lat * lateral_error_m * _sinc(heading_error_rad) - gains.k_head * heading_error_rad
    correction += feedforward - kappa_ref
    cap = gains.max_correction_per_m
    return kappa_ref + max(-cap, min(cap, correction))
