"""Missions shared by the tests: the small mission dicts several files use, and hypothesis strategies.

The dict builders return a fresh dict in the mission-file schema (docs/design.md §5.1) on every call, so
a test may edit its copy; tests/conftest.py exposes them as fixtures.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml
from hypothesis import strategies as st

from create_vc.mission import Mission, Pose, Robot, World

#: The paper experiment's limits (radius 0.17 m, 0.5 m/s, ±0.1 m/s², r_min 0.3 m) as a mission's robot.
PAPER_ROBOT = Robot(radius_m=0.17, max_speed_mps=0.5, accel_mps2=0.1, decel_mps2=0.1, min_turn_radius_m=0.3)

#: The one-box room: 4 m × 3 m with a 0.6 m × 1 m box, start and goal in opposite corners.
ONE_BOX_BOUNDARY = [[0, 0], [4, 0], [4, 3], [0, 3]]
ONE_BOX_OBSTACLE = [[1, 1], [1.6, 1], [1.6, 2], [1, 2]]


def robot_dict(model: str = "create2", **overrides: Any) -> dict[str, Any]:
    """The paper's robot limits in the mission-file schema; keyword arguments replace or add fields."""
    robot = {
        "model": model,
        "radius": 0.17,
        "max_speed": 0.5,
        "accel": 0.1,
        "decel": 0.1,
        "min_turn_radius": 0.3,
    }
    robot.update(overrides)
    return robot


def one_box_mission(
    name: str = "one-box",
    model: str = "create2",
    heading_deg: float | None = 0,
    goal_heading_deg: float | None = None,
    extra_obstacles: list[list[list[float]]] | None = None,
) -> dict[str, Any]:
    """The one-box room mission as a fresh dict: start (0.4, 0.4), goal (3.6, 2.6)."""
    start: dict[str, Any] = {"x": 0.4, "y": 0.4}
    if heading_deg is not None:
        start["heading"] = heading_deg
    goal: dict[str, Any] = {"x": 3.6, "y": 2.6}
    if goal_heading_deg is not None:
        goal["heading"] = goal_heading_deg
    return {
        "name": name,
        "robot": robot_dict(model),
        "world": {
            "boundary": copy.deepcopy(ONE_BOX_BOUNDARY),
            "obstacles": [copy.deepcopy(ONE_BOX_OBSTACLE), *copy.deepcopy(extra_obstacles or [])],
        },
        "start": start,
        "goal": goal,
    }


def write_mission_file(folder: Path, data: object, name: str = "mission.yaml") -> Path:
    """Write a mission dict as YAML (or a string as is) into ``folder``; returns the file's path."""
    path = folder / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data), encoding="utf-8")
    return path


@st.composite
def random_rooms(draw: st.DrawFn, robot: Robot, max_rects: int, goal_heading: bool = True) -> Mission:
    """A 6 m × 4 m room with 1 to ``max_rects`` rectangles, kept off the start and goal corners.

    The start heading is free or random; the goal heading too when ``goal_heading``.
    """
    rects = []
    for _ in range(draw(st.integers(1, max_rects))):
        x = draw(st.floats(1.0, 4.6).map(lambda v: round(v, 2)))
        y = draw(st.floats(0.3, 3.2).map(lambda v: round(v, 2)))
        w = draw(st.floats(0.1, 1.0).map(lambda v: round(v, 2)))
        h = draw(st.floats(0.1, 0.8).map(lambda v: round(v, 2)))
        rects.append(((x, y), (x + w, y), (x + w, min(y + h, 3.9)), (x, min(y + h, 3.9))))
    heading = draw(st.one_of(st.none(), st.floats(-3.1, 3.1)))
    goal = draw(st.one_of(st.none(), st.floats(-3.1, 3.1))) if goal_heading else None
    return Mission(
        robot=robot,
        world=World(((0, 0), (6, 0), (6, 4), (0, 4)), tuple(rects)),
        start=Pose(0.45, 0.45, heading),
        goal=Pose(5.55, 3.55, goal),
        name="random",
    )
