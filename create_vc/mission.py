"""Missions: the robot's limits, the room, start and goal, as plain frozen data in SI units.

The loader (``load_mission``) validates a YAML file against the schema in DESIGN.md and reports
every problem as one line naming the file and the field path.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Point = tuple[float, float]
Polygon = tuple[Point, ...]
ModelName = Literal["create1", "create2"]


@dataclass(frozen=True)
class Robot:
    """The robot's model and limits. Lengths in m, speeds in m/s, accelerations in m/s²."""

    model: ModelName = "create2"
    radius_m: float = 0.17
    max_speed_mps: float = 0.5
    accel_mps2: float = 0.1
    decel_mps2: float = 0.1
    reaction_time_s: float = 0.0
    min_turn_radius_m: float = 0.3
    max_lateral_accel_mps2: float | None = None
    safety_margin_m: float = 0.0


@dataclass(frozen=True)
class Pose:
    """A start or goal. ``heading_rad`` is None when the mission leaves it free."""

    x_m: float
    y_m: float
    heading_rad: float | None = None


@dataclass(frozen=True)
class World:
    """The outer wall (a simple polygon) and the obstacles (simple polygons, as written)."""

    boundary: Polygon
    obstacles: tuple[Polygon, ...] = ()


@dataclass(frozen=True)
class Mission:
    """One mission file, validated. ``source`` is the file it came from, for error messages."""

    robot: Robot
    world: World
    start: Pose
    goal: Pose
    name: str = "mission"
    source: str = "<memory>"
