"""The braking model of the vc-method: stopping distance d(v) and its inverse.

d(v) = v²/(2·decel) + reaction_time·v  (the paper's d(v) = k·v² with k = 1/(2·decel), eq. 1, when
reaction_time = 0). Its inverse gives the highest speed from which the robot can stop within a
clearance c: v = d⁻¹(c), the root of v²/(2a) + t·v − c = 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def braking_distance(
    speed_mps: ArrayLike, decel_mps2: float, reaction_time_s: float = 0.0
) -> NDArray[np.float64]:
    """Distance in m needed to stop from ``speed_mps`` at ``decel_mps2`` after ``reaction_time_s``."""
    v = np.abs(np.asarray(speed_mps, dtype=float))
    return v * v / (2.0 * decel_mps2) + reaction_time_s * v


def stoppable_speed(
    clearance_m: ArrayLike, decel_mps2: float, reaction_time_s: float = 0.0
) -> NDArray[np.float64]:
    """Highest speed in m/s whose braking distance fits in ``clearance_m`` (0 where clearance ≤ 0)."""
    c = np.maximum(np.asarray(clearance_m, dtype=float), 0.0)
    a, t = decel_mps2, reaction_time_s
    # Positive root of v²/(2a) + t v − c = 0, written to stay exact when t = 0: v = a(−t + √(t² + 2c/a)).
    return a * (np.sqrt(t * t + 2.0 * c / a) - t)
