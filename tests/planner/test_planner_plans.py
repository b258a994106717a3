"""The planner end to end: plans certify, exact is never slower than paper, random worlds."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, example, given, settings

from create_vc.errors import InputError, PlanningError
from create_vc.mission import Mission, Pose, Robot, World, mission_from_dict
from create_vc.planner import plan_mission
from tests.support.missions import is_no_route, random_rooms, random_rooms_anywhere, rects_apart, robot_dict
from tests.support.plan_check import check_trajectory

ROOM = {
    "name": "three-boxes",
    "robot": robot_dict("create1"),
    "world": {
        "boundary": [[0, 0], [6, 0], [6, 4], [0, 4]],
        "obstacles": [
            [[1.2, 0.8], [2.2, 0.8], [2.2, 2.0], [1.2, 2.0]],
            [[3.0, 1.6], [4.0, 1.6], [4.0, 3.2], [3.0, 3.2]],
            [[2.4, 2.6], [2.8, 2.6], [2.8, 3.6], [2.4, 3.6]],
        ],
    },
    "start": {"x": 0.5, "y": 0.5},
    "goal": {"x": 5.5, "y": 3.5},
}


def _mission(**changes) -> Mission:
    data = copy.deepcopy(ROOM)
    for key, value in changes.items():
        data[key] = value
    return mission_from_dict(data, "three-boxes.yaml")


def _check_plan(plan) -> None:
    cert = plan.certificate
    assert cert.ok, cert.violations
    assert cert.min_braking_margin >= -1e-9
    assert cert.max_accel <= plan.mission.robot.accel_mps2 * (1 + 1e-6)
    assert cert.max_decel <= plan.mission.robot.decel_mps2 * (1 + 1e-6)
    assert cert.max_curvature_ratio <= 1 + 1e-6
    tr = plan.trajectory
    samples = tr.sample()
    assert samples[0, 4] == 0.0 and samples[-1, 4] == 0.0
    np.testing.assert_allclose(samples[0, 1:3], [plan.mission.start.x_m, plan.mission.start.y_m], atol=1e-9)
    np.testing.assert_allclose(samples[-1, 1:3], [plan.mission.goal.x_m, plan.mission.goal.y_m], atol=1e-9)
    # An independent check (exact shapely clearance at 5 ms steps, finite-difference accelerations), not
    # the planner's own certify, which plan_mission already enforces.
    check = check_trajectory(plan.mission, tr, plan.safety)
    assert check.ok, check.violations


@pytest.mark.parametrize("cost", ["exact", "paper"])
def test_plans_certify(cost: str) -> None:
    plan = plan_mission(_mission(), cost)
    _check_plan(plan)
    assert plan.cost == cost
    assert plan.shortest is not None
    assert plan.route.nodes[0] == pytest.approx((0.5, 0.5))


def test_exact_is_never_slower_than_paper_with_headings() -> None:
    m = _mission(start={"x": 0.5, "y": 0.5, "heading": 180}, goal={"x": 5.5, "y": 3.5, "heading": -90})
    exact = plan_mission(m, "exact")
    paper = plan_mission(m, "paper", safety=exact.safety)  # the same model: exact ≤ paper
    _check_plan(exact)
    _check_plan(paper)
    assert exact.trajectory.travel_time_s <= paper.trajectory.travel_time_s + 1e-9


def test_unknown_cost_is_an_input_error() -> None:
    with pytest.raises(InputError, match="unknown cost"):
        plan_mission(_mission(), "fastest")


def test_blocked_goal_is_a_one_line_planning_error() -> None:
    # A wall across the room with a 0.2 m gap: the 0.34 m robot cannot pass.
    world = copy.deepcopy(ROOM["world"])
    world["obstacles"] = [
        [[3.0, 0.0], [3.2, 0.0], [3.2, 1.9], [3.0, 1.9]],
        [[3.0, 2.1], [3.2, 2.1], [3.2, 4.0], [3.0, 4.0]],
    ]
    with pytest.raises(PlanningError) as info:
        plan_mission(_mission(world=world))
    assert "\n" not in str(info.value)


ROBOT = Robot(
    model="create2", radius_m=0.17, max_speed_mps=0.5, accel_mps2=0.1, decel_mps2=0.1, min_turn_radius_m=0.3
)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mission=random_rooms(ROBOT, max_rects=5))
def test_random_worlds_plan_and_certify(mission: Mission) -> None:
    assume(rects_apart(mission.world.obstacles))  # touching obstacles: a known issue, see rects_apart
    try:
        exact = plan_mission(mission, "exact")
    except PlanningError as error:  # stacked rectangles can close the room: only that may stop it
        assert is_no_route(error), str(error)
        return
    _check_plan(exact)
    try:
        paper = plan_mission(mission, "paper", safety=exact.safety)  # the same model: exact ≤ paper
    except PlanningError as error:
        # The paper cost realizes its own route only (the Type A cost, blind to m(s)); under the robot's
        # margin that route may have no room where exact found one, e.g. a goal 8 cm from a wall reached
        # late: exact is then faster by far. Only that reason may stop it.
        assert "no route leaves room for the localization margin" in str(error), str(error)
        event("paper route without room")
        return
    _check_plan(paper)
    assert exact.trajectory.travel_time_s <= paper.trajectory.travel_time_s + 1e-9


def _anywhere(rects: tuple[tuple[float, float, float, float], ...], start: tuple[float, float],
              goal: tuple[float, float]) -> Mission:
    """A 6 m x 4 m room with axis-aligned rectangles (x0, y0, x1, y1), as random_rooms_anywhere makes them."""
    obstacles = tuple(((x0, y0), (x1, y0), (x1, y1), (x0, y1)) for x0, y0, x1, y1 in rects)
    world = World(boundary=((0.0, 0.0), (6.0, 0.0), (6.0, 4.0), (0.0, 4.0)), obstacles=obstacles)
    return Mission(robot=ROBOT, world=world, start=Pose(*start, None), goal=Pose(*goal, None),
                   name="random-anywhere", source="<memory>")


CREATE1 = Robot(
    model="create1", radius_m=0.17, max_speed_mps=0.5, accel_mps2=0.2, decel_mps2=0.15, min_turn_radius_m=0.2
)


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much]
)
@given(mission=random_rooms_anywhere(ROBOT, max_rects=6) | random_rooms_anywhere(CREATE1, max_rects=6))
# Found by this test (2026-12-17): a start 7.5 cm from a wall beside an obstacle's corner was joined to the
# roadmap by a segment skirting the corner at 1.5 mm, and no route had room for the margin.
@example(mission=_anywhere(((0.25, 1.0, 0.63, 2.0), (3.0, 1.0, 4.0, 2.0)), (0.875, 2.0), (1.0, 1.0)))
@example(mission=_anywhere(((0.25, 1.56, 0.63, 2.18), (2.75, 0.75, 3.75, 1.75)), (0.875, 2.062), (3.0, 2.5)))
# And a start 1.3 cm from the wall, closer than the margin allows moving: the error must say so (the
# margin check paired each interval with the smaller of the two margins its limit nodes use).
@example(mission=_anywhere(((1.0, 2.0, 2.0, 3.0),), (5.75, 0.183), (1.0, 1.0)))
def test_random_start_and_goal_plan_and_pass_the_independent_check(mission: Mission) -> None:
    try:
        exact = plan_mission(mission, "exact")
    except PlanningError as error:
        # Only "unreachable" may stop the planner (rectangles can wall an end in, or leave a gap narrower
        # than the robot); a failed certificate, profile or corner fit fails the test.
        assert is_no_route(error), str(error)
        event("no route")
        return
    _check_plan(exact)
    try:
        paper = plan_mission(mission, "paper", safety=exact.safety)  # the same model: exact ≤ paper
    except PlanningError as error:
        # The paper cost realizes its own route only (the Type A cost, blind to m(s)); under the robot's
        # margin that route may have no room where exact found one, e.g. a goal 8 cm from a wall reached
        # late: exact is then faster by far. Only that reason may stop it.
        assert "no route leaves room for the localization margin" in str(error), str(error)
        event("paper route without room")
        return
    _check_plan(paper)
    assert exact.trajectory.travel_time_s <= paper.trajectory.travel_time_s + 1e-9


def test_the_independent_check_catches_an_unsafe_trajectory() -> None:
    # The plan's route profiled as if every wall were 5 cm further away: too fast near the walls.
    from create_vc.planner.trajectory import build_trajectory

    plan = plan_mission(_mission())

    class Optimistic:
        def clearance(self, points):
            return plan.workspace.clearance(points) + 0.05

    m = plan.mission
    fast = build_trajectory(
        plan.route.polyline, Optimistic(), m.robot, m.start.heading_rad, m.goal.heading_rad
    )
    check = check_trajectory(m, fast)
    assert not check.ok
    assert any("braking margin" in v for v in check.violations)
    assert check.min_braking_margin_m < -0.01


def test_optional_robot_limits_are_honoured() -> None:
    robot = dict(ROOM["robot"], max_lateral_accel=0.08, reaction_time=0.2, safety_margin=0.03)
    plan = plan_mission(_mission(robot=robot))
    _check_plan(plan)
    tr = plan.trajectory
    # Braking distance includes the reaction time: c ≥ v²/(2·decel) + 0.2·v at every grid sample.
    d = tr.v**2 / (2 * 0.1) + 0.2 * tr.v
    assert np.all(tr.clearance - d >= -1e-9)
    assert plan.certificate.max_curvature_ratio <= 1 + 1e-6
    slower = plan_mission(_mission())
    assert tr.travel_time_s > slower.trajectory.travel_time_s


def test_a_chord_never_squeezes_past_a_corner_the_profile_cannot_drive() -> None:
    # Found by the property test above: the paper route runs along a corridor with 2.5 cm clearance, and
    # simplification used to accept a chord passing a box corner at 4 mm, where the limit curve drops to 0
    # ("the paper route cannot be realized"). A chord must keep at least one profile grid step.
    boxes = (
        ((3.0, 1.0), (4.0, 1.0), (4.0, 1.5), (3.0, 1.5)),
        ((1.0, 1.0), (2.0, 1.0), (2.0, 1.5), (1.0, 1.5)),
        ((1.0, 0.39), (2.0, 0.39), (2.0, 0.89), (1.0, 0.89)),
        ((3.0, 2.5), (4.0, 2.5), (4.0, 3.0), (3.0, 3.0)),
        ((2.0, 0.47), (3.0, 0.47), (3.0, 0.97), (2.0, 0.97)),
    )
    mission = Mission(
        ROBOT, World(((0, 0), (6, 0), (6, 4), (0, 4)), boxes), Pose(0.45, 0.45), Pose(5.55, 3.55)
    )
    for cost in ("exact", "paper"):
        _check_plan(plan_mission(mission, cost))
