"""Plane geometry shared by the planner, the plan file, the executive and the script compiler.

Angle helpers live here so every part wraps headings the same way; the plan's segment types (line,
arc, turn in place) join them as the one description of a path that every consumer reads.
"""

from __future__ import annotations

import math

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
