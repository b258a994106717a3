"""Step allocation: the fastest staircase under B per segment, and the steps shared out by a knapsack.

Each segment's best staircase with k = 1, 2, ... steps is an exact dynamic programme on the leg's grid
(a step of speed u over [s_a, s_b] needs u ≤ min B there; speeds round down to whole mm/s, the Drive
command's unit); ``allocate`` then gives each segment its step count so that the summed travel time
is least within the script's step budget.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Stair:
    """Best staircase of one segment for each step count: times[k-1] and breakpoints (grid indices)."""

    times: tuple[float, ...]
    cuts: tuple[tuple[int, ...], ...]
    speeds: tuple[tuple[float, ...], ...]


def floor_mm(speed_mps: FloatArray) -> FloatArray:
    """Round speeds down to whole mm/s, the Drive command's unit (never upward)."""
    return np.floor(np.asarray(speed_mps) * 1000.0 + 1e-9) / 1000.0


def staircase(s: FloatArray, backward: FloatArray, max_steps: int) -> Stair:
    """Exact min-time staircase under B on grid points s (k = 1..max_steps steps)."""
    n = s.size
    cost = np.full((n, n), np.inf)
    speed = np.zeros((n, n))
    for i in range(n - 1):
        u = floor_mm(np.minimum.accumulate(backward[i:]))[1:]
        speed[i, i + 1 :] = u
        with np.errstate(divide="ignore"):
            cost[i, i + 1 :] = np.where(u > 0.0, (s[i + 1 :] - s[i]) / np.where(u > 0.0, u, 1.0), np.inf)
    dp = np.full(n, np.inf)
    dp[0] = 0.0
    parents: list[NDArray[np.intp]] = []
    times: list[float] = []
    cuts: list[tuple[int, ...]] = []
    speeds: list[tuple[float, ...]] = []
    for _ in range(min(max_steps, n - 1)):  # n grid points hold at most n - 1 steps
        total = dp[:, None] + cost
        arg = np.argmin(total, axis=0)
        dp = total[arg, np.arange(n)]
        parents.append(arg)
        times.append(float(dp[-1]))
        # Reconstruct the path for this step count.
        j, path = n - 1, [n - 1]
        for parent in reversed(parents):
            j = int(parent[j])
            path.append(j)
        path.reverse()
        cuts.append(tuple(path))
        speeds.append(tuple(float(speed[a, b]) for a, b in zip(path[:-1], path[1:], strict=True)))
    return Stair(tuple(times), tuple(cuts), tuple(speeds))


def allocate(stairs: Sequence[Stair], budget_steps: int) -> list[int] | None:
    """Steps per segment (≥ 1 each, total ≤ budget) minimising the summed time; None if it cannot fit."""
    n = len(stairs)
    if n > budget_steps:
        return None
    inf = math.inf
    # best[j][k]: least time of the first j segments using exactly k steps.
    best = [[inf] * (budget_steps + 1) for _ in range(n + 1)]
    choice = [[0] * (budget_steps + 1) for _ in range(n + 1)]
    best[0][0] = 0.0
    for j, stair in enumerate(stairs):
        for k in range(budget_steps + 1):
            if best[j][k] == inf:
                continue
            for m, t in enumerate(stair.times, start=1):
                if k + m > budget_steps:
                    break
                if best[j][k] + t < best[j + 1][k + m] - 1e-9:
                    best[j + 1][k + m] = best[j][k] + t
                    choice[j + 1][k + m] = m
    k_best = min(range(budget_steps + 1), key=lambda k: (best[n][k], k))
    if best[n][k_best] == inf:
        return None
    out = [0] * n
    k = k_best
    for j in range(n, 0, -1):
        out[j - 1] = choice[j][k]
        k -= out[j - 1]
    return out
