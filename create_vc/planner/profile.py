"""The maximal velocity profile under a limit curve: bang-bang forward/backward passes (paper §6.1).

Between two grid samples the robot moves with constant acceleration, so v² is linear in s there:
v1² = v0² + 2·a·Δs. The forward pass accelerates at +accel wherever the limit allows; the backward pass
brakes at −decel so every limit (and the final rest) is met. In u = v² the forward pass is
u_i = min(L_i, u_{i-1} + 2a·Δs_i), and with S_i = s_i that is u_i = 2a·S_i + min_{j≤i}(L_j − 2a·S_j):
a running minimum, so both passes are exact and vectorised (no per-sample Python loop).

The result is bang-bang on the grid: every interval runs at +accel, at −decel, or touches the limit
curve, except the one interval per peak where acceleration turns into braking between two samples
(it then holds a milder constant acceleration; the time lost is below Δs/v for that interval).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from create_vc.errors import PlanningError


def _check_grid(s: NDArray[np.float64]) -> None:
    if s.ndim != 1 or s.size < 2:
        raise PlanningError("velocity profile needs at least two samples along the path")
    if np.any(np.diff(s) <= 0.0) or not np.all(np.isfinite(s)):
        raise PlanningError("velocity profile needs strictly increasing, finite path positions s")


def max_velocity_profile(
    s: ArrayLike,
    v_limit: ArrayLike,
    accel_mps2: float,
    decel_mps2: float,
    v_start: float = 0.0,
    v_end: float = 0.0,
) -> NDArray[np.float64]:
    """The fastest speed at each s with v ≤ v_limit, |dv/dt| within accel/decel and the given end speeds.

    Raises PlanningError if the limit is zero at an interior sample (the robot would have to stop in
    the middle of a segment: the route touches an obstacle) or the end speeds exceed the limit.
    """
    s_arr = np.asarray(s, dtype=float)
    lim = np.asarray(v_limit, dtype=float)
    _check_grid(s_arr)
    if lim.shape != s_arr.shape:
        raise PlanningError("velocity profile: v_limit must have one value per path sample")
    if accel_mps2 <= 0.0 or decel_mps2 <= 0.0:
        raise PlanningError("velocity profile: accel and decel must be positive")
    if np.any(np.isnan(lim)):
        raise PlanningError("velocity profile: the limit curve contains NaN")
    interior = lim[1:-1]
    if interior.size and np.min(interior) <= 0.0:
        k = 1 + int(np.argmin(interior))
        raise PlanningError(
            f"the speed limit drops to 0 at s = {s_arr[k]:.3f} m: the path touches an obstacle"
        )
    if v_start > lim[0] + 1e-12 or v_end > lim[-1] + 1e-12 or v_start < 0.0 or v_end < 0.0:
        raise PlanningError("velocity profile: start/end speed outside the limit curve")

    u_lim = np.maximum(lim, 0.0) ** 2
    u_lim[0] = v_start**2
    u_lim[-1] = v_end**2
    # Forward pass (acceleration limit).
    fwd = 2.0 * accel_mps2 * s_arr
    u = fwd + np.minimum.accumulate(u_lim - fwd)
    # Backward pass (deceleration limit): the same running minimum on the distance to the end.
    back = 2.0 * decel_mps2 * (s_arr[-1] - s_arr)
    u_b = back + np.minimum.accumulate((u - back)[::-1])[::-1]
    u = np.minimum(u, u_b)
    v = np.sqrt(np.maximum(u, 0.0))
    v[0], v[-1] = v_start, v_end
    return v


def profile_times(s: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """Cumulative time at each sample: Δt = 2Δs/(v0 + v1), exact for constant acceleration per interval.

    Raises PlanningError if the robot would be at rest across an interval (v0 = v1 = 0 with Δs > 0).
    """
    s_arr = np.asarray(s, dtype=float)
    v_arr = np.asarray(v, dtype=float)
    _check_grid(s_arr)
    ds = np.diff(s_arr)
    vsum = v_arr[:-1] + v_arr[1:]
    if np.any(vsum <= 0.0):
        k = int(np.argmax(vsum <= 0.0))
        raise PlanningError(f"the robot would be at rest between s = {s_arr[k]:.3f} and {s_arr[k + 1]:.3f} m")
    return np.concatenate(([0.0], np.cumsum(2.0 * ds / vsum)))


def interval_accelerations(s: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """The constant acceleration on each grid interval, a = (v1² − v0²)/(2Δs)."""
    s_arr = np.asarray(s, dtype=float)
    v_arr = np.asarray(v, dtype=float)
    return (v_arr[1:] ** 2 - v_arr[:-1] ** 2) / (2.0 * np.diff(s_arr))
