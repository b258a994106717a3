"""Shared helpers for the roadmap and vcgraph tests: random worlds and a brute-force distance."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from create_vc.mission import Robot, World

ROBOT = Robot(model="create1", radius_m=0.17, max_speed_mps=0.5, accel_mps2=0.1, decel_mps2=0.1,
              min_turn_radius_m=0.3)


def box(x0: float, y0: float, x1: float, y1: float) -> tuple[tuple[float, float], ...]:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def ring_segments(ring) -> np.ndarray:
    pts = np.asarray(ring, dtype=float)
    return np.stack([pts, np.roll(pts, -1, axis=0)], axis=1)


def brute_distance(world: World, points: np.ndarray) -> np.ndarray:
    """Unsigned distance from points to the nearest edge of the boundary or of any obstacle as written."""
    segs = np.concatenate([ring_segments(world.boundary)] + [ring_segments(o) for o in world.obstacles])
    a, d = segs[:, 0], segs[:, 1] - segs[:, 0]
    p = np.asarray(points, dtype=float)[:, None, :] - a[None]
    t = np.clip(np.einsum("nsk,sk->ns", p, d) / np.einsum("sk,sk->s", d, d), 0, 1)
    diff = p - t[..., None] * d[None]
    return np.sqrt(np.min(np.einsum("nsk,nsk->ns", diff, diff), axis=1))


@st.composite
def random_worlds(draw, max_obstacles: int = 5) -> World:
    """A 6 m × 4 m room with axis-aligned rectangles and convex triangles that may touch or overlap."""
    def grid(lo: float, hi: float):
        return st.floats(lo, hi).map(lambda v: round(v, 2))

    coordinate = grid(0.3, 5.2)
    obstacles = []
    for _ in range(draw(st.integers(1, max_obstacles))):
        x, y = draw(coordinate), draw(grid(0.3, 3.2))
        w, h = draw(grid(0.1, 1.2)), draw(grid(0.1, 1.0))
        if draw(st.booleans()):
            obstacles.append(box(x, y, min(x + w, 6.0), min(y + h, 4.0)))
        else:
            obstacles.append(((x, y), (min(x + w, 6.0), y), (x + w / 3, min(y + h, 4.0))))
    return World(box(0, 0, 6, 4), tuple(obstacles))
