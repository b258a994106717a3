"""Missions shared by the tests: the small mission dicts several files use, and hypothesis strategies.

The dict builders return a fresh dict in the mission-file schema (docs/design.md §5.1) on every call, so
a test may edit its copy; tests/conftest.py exposes them as fixtures.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import yaml
from hypothesis import assume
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
Rect = tuple[tuple[float, float], ...]


def _rects(
    draw: st.DrawFn,
    max_rects: int,
    x: tuple[float, float],
    y: tuple[float, float],
    w_max: float,
    h_max: float,
) -> list[Rect]:
    """1 to ``max_rects`` axis-aligned rectangles, corners on a 1 cm grid, kept 0.1 m inside a 6 × 4 room."""
    rects: list[Rect] = []
    for _ in range(draw(st.integers(1, max_rects))):
        x0 = draw(st.floats(*x).map(lambda v: round(v, 2)))
        y0 = draw(st.floats(*y).map(lambda v: round(v, 2)))
        x1 = min(x0 + draw(st.floats(0.1, w_max).map(lambda v: round(v, 2))), 5.9)
        y1 = min(y0 + draw(st.floats(0.1, h_max).map(lambda v: round(v, 2))), 3.9)
        rects.append(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))
    return rects


@st.composite
def random_rooms(draw: st.DrawFn, robot: Robot, max_rects: int, goal_heading: bool = True) -> Mission:
    """A 6 m × 4 m room with 1 to ``max_rects`` rectangles, kept off the start and goal corners.

    The start heading is free or random; the goal heading too when ``goal_heading``.
    """
    rects = _rects(draw, max_rects, x=(1.0, 4.6), y=(0.3, 3.2), w_max=1.0, h_max=0.8)
    heading = draw(st.one_of(st.none(), st.floats(-3.1, 3.1)))
    goal = draw(st.one_of(st.none(), st.floats(-3.1, 3.1))) if goal_heading else None
    return Mission(
        robot=robot,
        world=World(((0, 0), (6, 0), (6, 4), (0, 4)), tuple(rects)),
        start=Pose(0.45, 0.45, heading),
        goal=Pose(5.55, 3.55, goal),
        name="random",
    )


@st.composite
def random_rooms_anywhere(
    draw: st.DrawFn, robot: Robot, max_rects: int, goal_heading: bool = True
) -> Mission:
    """A 6 m × 4 m room with 1 to ``max_rects`` rectangles anywhere and start and goal anywhere free.

    Start and goal are at least 1 m apart, each with the robot fully in free space (shapely distance to
    every wall and rectangle above radius + safety margin + 1 cm); rectangles may wall one of them in,
    which the planner must then report as unreachable.
    """
    import shapely

    rects = _rects(draw, max_rects, x=(0.2, 5.0), y=(0.2, 3.4), w_max=1.2, h_max=1.0)
    assume(rects_apart(rects))
    boundary = ((0.0, 0.0), (6.0, 0.0), (6.0, 4.0), (0.0, 4.0))
    walls = shapely.union_all([shapely.Polygon(boundary).exterior, *[shapely.Polygon(r) for r in rects]])
    need = robot.radius_m + robot.safety_margin_m + 0.01

    def free_point() -> tuple[float, float]:
        x = draw(st.floats(need, 6.0 - need).map(lambda v: round(v, 3)))
        y = draw(st.floats(need, 4.0 - need).map(lambda v: round(v, 3)))
        p = shapely.Point(x, y)
        assume(walls.distance(p) > need and not any(shapely.Polygon(r).contains(p) for r in rects))
        return x, y

    start, goal = free_point(), free_point()
    assume(math.dist(start, goal) >= 1.0)
    heading = draw(st.one_of(st.none(), st.floats(-3.1, 3.1)))
    goal_h = draw(st.one_of(st.none(), st.floats(-3.1, 3.1))) if goal_heading else None
    return Mission(
        robot=robot,
        world=World(boundary, tuple(rects)),
        start=Pose(start[0], start[1], heading),
        goal=Pose(goal[0], goal[1], goal_h),
        name="random-anywhere",
    )


def rects_apart(rects: list[Rect] | tuple[Rect, ...], gap_m: float = 0.02) -> bool:
    """True when no two rectangles touch or overlap (each pair at least ``gap_m`` apart).

    Known planner issue (roadmap/vc-graph, not the trajectory code): obstacles that touch at a corner
    or share an edge can give a paper route through the contact, which then cannot be realized ("the
    speed limit drops to 0 ... the path touches an obstacle"); e.g. boxes (1,1)-(2,2), (2,1)-(2.5,2),
    (2.5,2)-(2.62,3), start (2.875, 2.25), goal (1, 3). The property tests keep obstacles apart until
    that is fixed; see the integration report.
    """
    import shapely

    polys = [shapely.Polygon(r) for r in rects]
    return all(a.distance(b) >= gap_m for i, a in enumerate(polys) for b in polys[i + 1 :])


#: PlanningError messages that mean "there is no way from start to goal" (vcgraph's unreachable cases):
#: walls separate them, the widest gap is narrower than the robot, or an end cannot reach the roadmap.
NO_ROUTE_MESSAGES = (
    "cannot be reached from start",
    "no roadmap point can be reached",
    "has no roadmap",
    # Under the robot's safety model: every route passes (or ends) closer to a wall than the localization
    # margin m(s) allows, e.g. a random goal 2 cm from a wall. Never raised under the paper's model (m = 0).
    "no route leaves room for the localization margin",
)


def is_no_route(error: Exception) -> bool:
    """True when a PlanningError says the goal is unreachable, not that the planner failed."""
    return any(m in str(error) for m in NO_ROUTE_MESSAGES)
