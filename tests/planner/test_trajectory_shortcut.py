"""Time-aware shortcuts (create_vc.planner.shortcut) and their use by the exact cost."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

from create_vc.errors import PlanningError
from create_vc.mission import Mission, Pose, Robot, World
from create_vc.planner import plan_mission
from create_vc.planner.clearance import PathClearance
from create_vc.planner.shortcut import _SampledField, quick_time, shorten_polyline
from create_vc.planner.trajectory import build_trajectory
from create_vc.planner.workspace import Workspace
from tests.support.missions import is_no_route, random_rooms, random_rooms_anywhere, rects_apart
from tests.support.plan_check import check_trajectory

ROBOT = Robot(
    model="create1", radius_m=0.17, max_speed_mps=0.5, accel_mps2=0.1, decel_mps2=0.1, min_turn_radius_m=0.3
)

# An L-shaped corridor 4 m wide: east along y ∈ [0, 4], then north along x ∈ [4, 8]. Its centre line (the
# GVD) is far from the walls, so cutting the inner corner keeps full-speed clearance.
L_BOUNDARY = ((0.0, 0.0), (8.0, 0.0), (8.0, 8.0), (4.0, 8.0), (4.0, 4.0), (0.0, 4.0))
L_MISSION = Mission(
    robot=ROBOT,
    world=World(L_BOUNDARY, ()),
    start=Pose(0.5, 2.0, 0.0),
    goal=Pose(6.0, 7.5),
    name="l-corridor",
)


def _unshortened(plan) -> float:
    """Travel time of the plan's route realized by the plain builder (the paper's trajectory rules)."""
    m = plan.mission
    tr = build_trajectory(
        plan.route.polyline, plan.workspace, m.robot, m.start.heading_rad, m.goal.heading_rad,
        safety=plan.safety,
    )
    return tr.travel_time_s


def test_l_corridor_shortcut_is_faster_than_following_the_gvd() -> None:
    exact = plan_mission(L_MISSION, "exact")
    paper = plan_mission(L_MISSION, "paper", safety=exact.safety)  # the same model
    assert exact.certificate.ok and paper.certificate.ok
    gvd = _unshortened(exact)
    assert exact.trajectory.travel_time_s < gvd - 0.1
    assert exact.trajectory.travel_time_s < paper.trajectory.travel_time_s - 0.1
    assert exact.trajectory.length_m < paper.trajectory.length_m


def test_chord_through_a_wall_is_not_free() -> None:
    wall = ((1.5, 0.0), (2.5, 0.0), (2.5, 3.0), (1.5, 3.0))
    ws = Workspace(World(((0, 0), (4, 0), (4, 4), (0, 4)), (wall,)), ROBOT)
    route = np.array([[0.5, 0.5], [0.5, 3.5], [3.5, 3.5], [3.5, 0.5]])
    field_ = _SampledField(ROBOT, ws.inflation_m, np.asarray(ws.wall_segments))
    assert field_.chord_floor(route[0], route[-1]) <= 0.0
    assert field_.chord_floor(route[0], route[1]) > 0.0
    assert quick_time(route[[0, 3]], field_, ROBOT) == math.inf
    assert math.isfinite(quick_time(route, field_, ROBOT))


def test_shortened_polyline_keeps_its_ends_and_stays_free() -> None:
    plan = plan_mission(L_MISSION, "paper")
    fast = PathClearance(plan.workspace)
    heading = L_MISSION.start.heading_rad
    candidates = shorten_polyline(plan.route.polyline, fast, plan.workspace, ROBOT, heading)
    assert candidates  # the corner of the L is worth cutting
    for poly in candidates:
        np.testing.assert_allclose(poly[0], plan.route.polyline[0])
        np.testing.assert_allclose(poly[-1], plan.route.polyline[-1])
        for a, b in zip(poly[:-1], poly[1:], strict=True):
            assert plan.workspace.segment_clearance(a, b) > 0.0
    # The chord candidate is shorter than the route it came from.
    length = float(np.sum(np.hypot(*np.diff(candidates[0], axis=0).T)))
    assert length < float(np.sum(np.hypot(*np.diff(plan.route.polyline, axis=0).T))) - 0.3


def test_start_heading_against_the_route_still_certifies() -> None:
    mission = Mission(ROBOT, L_MISSION.world, Pose(0.8, 2.0, math.pi), L_MISSION.goal, name="backwards")
    plan = plan_mission(mission, "exact")
    assert plan.certificate.ok
    assert plan.trajectory.travel_time_s <= _unshortened(plan) + 1e-9


@settings(
    max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much]
)
@given(
    mission=random_rooms(ROBOT, max_rects=4, goal_heading=False)
    | random_rooms_anywhere(ROBOT, max_rects=5, goal_heading=False)
)
def test_shortcut_plans_certify_and_are_never_slower(mission: Mission) -> None:
    assume(rects_apart(mission.world.obstacles))  # touching obstacles: a known issue, see rects_apart
    try:
        plan = plan_mission(mission, "exact")
    except PlanningError as error:  # only "unreachable" may stop it (see tests.support.missions)
        assert is_no_route(error), str(error)
        return
    assert plan.certificate.ok, plan.certificate.violations
    # Shortcuts leave the route's GVD edges for open floor: check them independently of certify.
    check = check_trajectory(mission, plan.trajectory, plan.safety)
    assert check.ok, check.violations
    assert plan.trajectory.travel_time_s <= _unshortened(plan) + 1e-9


@pytest.mark.parametrize("name", ["paper_experiment", "cluster_i", "cluster_ii", "city_blocks", "office"])
def test_missions_shortcut_never_slower(name: str) -> None:
    from create_vc.mission import load_mission

    plan = plan_mission(load_mission(f"missions/{name}.yaml"), "exact")
    assert plan.certificate.ok
    assert plan.trajectory.travel_time_s <= _unshortened(plan) + 1e-9


def test_a_candidate_route_that_cannot_be_driven_gets_no_estimate_not_an_error() -> None:
    # Found by the property test above: one candidate squeezes past a box at 1 cm clearance, where the
    # estimate's limit (c_i + c_{i+1} − Δs)/2 is ~1e-16 m; its v² vanished in the profile's rounding and
    # the estimate raised "the robot would be at rest" out of plan_mission instead of ranking it last.
    from create_vc.planner.trajectory import estimate_travel_time
    from create_vc.planner.vcgraph import plan_routes

    box = ((1.0, 1.0), (2.0, 1.0), (2.0, 2.0), (1.0, 2.0))
    other = ((4.53, 1.0), (5.64, 1.0), (5.64, 2.0), (4.53, 2.0))
    world = World(((0.0, 0.0), (6.0, 0.0), (6.0, 4.0), (0.0, 4.0)), (other, box))
    mission = Mission(ROBOT, world, Pose(3.0, 1.0), Pose(1.0, 0.5), name="squeeze")
    ws = Workspace.from_mission(mission)
    routes = plan_routes(ws, mission.start, mission.goal, k=8)
    estimates = [estimate_travel_time(r.polyline, ws, ROBOT, r.clearance) for r in routes.candidates]
    assert math.inf in estimates and min(estimates) < math.inf
    plan = plan_mission(mission, "exact")
    check = check_trajectory(mission, plan.trajectory, plan.safety)
    assert check.ok, check.violations
