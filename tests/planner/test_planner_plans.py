"""The planner end to end: plans certify, exact is never slower than paper, random worlds."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from create_vc.errors import InputError, PlanningError
from create_vc.mission import Mission, Robot, mission_from_dict
from create_vc.planner import plan_mission
from create_vc.planner.trajectory import certify
from tests.support.missions import random_rooms

ROOM = {
    "name": "three-boxes",
    "robot": {
        "model": "create1",
        "radius": 0.17,
        "max_speed": 0.5,
        "accel": 0.1,
        "decel": 0.1,
        "min_turn_radius": 0.3,
    },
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
    # An independent re-check: fresh certification against the workspace gives the same verdict.
    assert certify(tr, plan.workspace, plan.mission.robot).ok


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
    paper = plan_mission(m, "paper")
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




@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mission=random_rooms(ROBOT, max_rects=5))
def test_random_worlds_plan_and_certify(mission: Mission) -> None:
    try:
        exact = plan_mission(mission, "exact")
    except PlanningError as error:  # unreachable is allowed; failing the certificate is not
        assert "certification" not in str(error)
        return
    _check_plan(exact)
    paper = plan_mission(mission, "paper")
    _check_plan(paper)
    assert exact.trajectory.travel_time_s <= paper.trajectory.travel_time_s + 1e-9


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
