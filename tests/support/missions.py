"""Hypothesis strategies for random missions shared by the planner's property tests."""

from __future__ import annotations

from hypothesis import strategies as st

from create_vc.mission import Mission, Pose, Robot, World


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
