"""Synthetic plans in the plan-file dict form (docs/design.md §5.2), shared by the executive tests."""

from __future__ import annotations

import math

import numpy as np


def l_path_segments(turn_at_start: float | None = None) -> list[dict]:
    """A 1 m line east, a quarter arc (r = 0.5 m) to the left, a 1 m line north."""
    segs: list[dict] = []
    if turn_at_start is not None:
        segs.append(
            {"kind": "turn", "at": [0.0, 0.0], "start_heading": turn_at_start, "sweep": -turn_at_start}
        )
    segs += [
        {"kind": "line", "start": [0.0, 0.0], "end": [1.0, 0.0]},
        {
            "kind": "arc",
            "center": [1.0, 0.5],
            "radius": 0.5,
            "start_angle": -math.pi / 2,
            "sweep": math.pi / 2,
        },
        {"kind": "line", "start": [1.5, 0.5], "end": [1.5, 1.5]},
    ]
    return segs


def l_path_point(s: float) -> tuple[float, float, float]:
    """Exact (x, y, heading) of the L path at arc length s."""
    a = math.pi / 4  # arc length 0.5·π/2
    if s <= 1.0:
        return s, 0.0, 0.0
    if s <= 1.0 + a:
        phi = -math.pi / 2 + (s - 1.0) / 0.5
        return 1.0 + 0.5 * math.cos(phi), 0.5 + 0.5 * math.sin(phi), phi + math.pi / 2
    return 1.5, 0.5 + (s - 1.0 - a), math.pi / 2


def trapezoid_samples(
    length: float, point, vmax: float = 0.3, accel: float = 0.1, decel: float = 0.1, dt: float = 0.05
) -> np.ndarray:
    """[t, x, y, heading, v] of a trapezoidal speed profile along a path given by ``point(s)``."""
    s_grid = np.linspace(0.0, length, 4001)
    v = np.minimum.reduce(
        [np.full_like(s_grid, vmax), np.sqrt(2 * accel * s_grid), np.sqrt(2 * decel * (length - s_grid))]
    )
    # time by integrating ds / v (midpoint), starting at rest
    v_mid = np.maximum((v[1:] + v[:-1]) / 2, 1e-9)
    t = np.concatenate([[0.0], np.cumsum(np.diff(s_grid) / v_mid)])
    t_out = np.arange(0.0, t[-1], dt)
    t_out = np.append(t_out, t[-1])
    s_out = np.interp(t_out, t, s_grid)
    v_out = np.interp(s_out, s_grid, v)
    rows = [[tt, *point(ss), vv] for tt, ss, vv in zip(t_out, s_out, v_out, strict=True)]
    return np.array(rows)


def l_plan(turn_at_start: float | None = None, vmax: float = 0.3) -> dict:
    length = 2.0 + math.pi / 4
    return {
        "format": "create-vc/plan@1",
        "segments": l_path_segments(turn_at_start),
        "samples": trapezoid_samples(length, l_path_point, vmax).tolist(),
        "length": length,
    }
