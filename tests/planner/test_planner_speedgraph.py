"""The speedgraph cost (create_vc.planner.optimize, issue 19): never slower than exact, certified, checked
independently (tests/support/plan_check.py), and faster on cluster_ii where the Voronoi route leaves time."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from create_vc.errors import PlanningError
from create_vc.mission import Mission, Robot, load_mission
from create_vc.planner import plan_mission
from create_vc.planner.clearance import PathClearance
from create_vc.planner.limits import arc_speed_limit, turn_duration_s
from create_vc.planner.optimize import (
    ControlPolygon,
    _Objective,
    _profile_time,
    _scipy_openblas,
    _single_threaded_blas,
    control_polygon,
    fit_radii,
    same_homotopy,
    segments_of,
    with_end_turns,
)
from create_vc.planner.profile import max_velocity_profile, profile_times
from create_vc.planner.trajectory import trajectory_from_segments
from create_vc.safety import SafetyModel
from tests.support.missions import is_no_route, random_rooms, rects_apart
from tests.support.plan_check import check_trajectory

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
ROBOT = Robot(
    model="create2", radius_m=0.17, max_speed_mps=0.5, accel_mps2=0.1, decel_mps2=0.1, min_turn_radius_m=0.3
)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mission=random_rooms(ROBOT, max_rects=4), robot_model=st.booleans())
def test_speedgraph_is_never_slower_than_exact_and_passes_the_independent_check(
    mission: Mission, robot_model: bool
) -> None:
    assume(rects_apart(mission.world.obstacles))  # touching obstacles: a known roadmap issue
    model = SafetyModel.for_robot(mission.robot) if robot_model else SafetyModel.paper(mission.robot)
    try:
        exact = plan_mission(mission, "exact", safety=model)
    except PlanningError as error:
        assert is_no_route(error), str(error)
        return
    fast = plan_mission(mission, "speedgraph", safety=model)
    assert fast.trajectory.travel_time_s <= exact.trajectory.travel_time_s + 1e-9
    assert fast.certificate.ok, fast.certificate.violations
    check = check_trajectory(mission, fast.trajectory, model)  # first principles, not the certifier
    assert check.ok, check.violations
    end = fast.trajectory.sample()[-1]
    assert math.hypot(end[1] - mission.goal.x_m, end[2] - mission.goal.y_m) < 1e-6


def test_cluster_ii_gets_faster_and_stays_safe() -> None:
    mission = load_mission(MISSIONS / "cluster_ii.yaml")
    model = SafetyModel.paper(mission.robot)
    exact = plan_mission(mission, "exact", safety=model)
    fast = plan_mission(mission, "speedgraph", safety=model)
    # exact 34.3 s when written, speedgraph 30.7 s (the fine reference: 31.0 s): at least 8 % faster
    assert fast.trajectory.travel_time_s < 0.92 * exact.trajectory.travel_time_s
    check = check_trajectory(mission, fast.trajectory, model)
    assert check.ok, check.violations


def test_the_control_polygon_rebuilds_the_trajectory() -> None:
    """Lines and arcs rebuilt from the tangent polygon profile to the planner's own trajectory."""
    mission = load_mission(MISSIONS / "paper_experiment.yaml")
    model = SafetyModel.paper(mission.robot)
    plan = plan_mission(mission, "exact", safety=model)
    poly = control_polygon(plan.trajectory)
    assert poly is not None
    segs = with_end_turns(segments_of(poly), mission)
    rebuilt = trajectory_from_segments(segs, PathClearance(plan.workspace), mission.robot, safety=model)
    assert rebuilt.travel_time_s == pytest.approx(plan.trajectory.travel_time_s, abs=1e-6)
    assert rebuilt.length_m == pytest.approx(plan.trajectory.length_m, abs=1e-6)


def test_batched_profile_time_matches_the_profile_module() -> None:
    rng = np.random.default_rng(3)
    s = np.cumsum(np.concatenate(([0.0], rng.uniform(0.01, 0.05, 300))))
    lim = rng.uniform(0.05, 0.5, s.size)
    v = max_velocity_profile(s, lim, 0.1, 0.15)
    expected = profile_times(s, v)[-1]
    got = _profile_time(s[None, :], lim[None, :].copy(), 0.1, 0.15)[0]
    assert got == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("a_lat", [None, 0.2])
def test_arc_caps_and_spin_times_match_the_limits_module(a_lat: float | None) -> None:
    mission = load_mission(MISSIONS / "paper_experiment.yaml")
    robot = Robot(
        model="create1", radius_m=0.17, max_speed_mps=0.5, accel_mps2=0.1, decel_mps2=0.1,
        min_turn_radius_m=0.3, max_lateral_accel_mps2=a_lat,
    )
    mission = Mission(robot=robot, world=mission.world, start=mission.start, goal=mission.goal, name="m")
    plan = plan_mission(mission, "exact")
    poly = control_polygon(plan.trajectory)
    assert poly is not None
    flat = lambda p: np.ones(len(p))  # noqa: E731 - a stand-in clearance field
    obj = _Objective(poly, mission, flat, SafetyModel.paper(robot), False, False)  # type: ignore[arg-type]
    radii = np.array([0.3, 0.45, 1.0, 2.5])
    assert obj.arc_caps(radii) == pytest.approx([arc_speed_limit(float(r), robot) for r in radii], rel=1e-12)
    sweeps = np.array([0.01, 0.5, 1.5, 3.0])
    spins = [turn_duration_s(float(a), robot) for a in sweeps]
    assert obj._spin_time(sweeps) == pytest.approx(spins, rel=1e-12)


def test_homotopy_check_tells_the_two_sides_of_an_obstacle_apart() -> None:
    mission = load_mission(MISSIONS / "paper_experiment.yaml")
    # The paper's model: under the robot's margin m(s) the experiment's shortest route cannot be driven
    # (plan.shortest is None), and this test needs both routes.
    plan = plan_mission(mission, "exact", safety=SafetyModel.paper(mission.robot))
    ws = plan.workspace
    path = plan.trajectory.pose_at_s(plan.trajectory.s)[:, :2]
    assert same_homotopy(path, path + 1e-3 * np.sin(np.linspace(0, 3, len(path)))[:, None], ws)
    other = plan.shortest
    assert other is not None
    short = other.pose_at_s(other.s)[:, :2]
    # the experiment's vc route and its shortest route pass different sides of an obstacle
    assert not same_homotopy(path, short, ws)


def test_scipy_blas_runs_single_threaded_during_the_solve_and_is_restored_after() -> None:
    lib = _scipy_openblas()
    before = None if lib is None else int(lib.scipy_openblas_get_num_threads())
    with _single_threaded_blas():
        if lib is not None:
            assert int(lib.scipy_openblas_get_num_threads()) == 1
    if lib is not None:
        assert int(lib.scipy_openblas_get_num_threads()) == before
    with pytest.raises(RuntimeError), _single_threaded_blas():  # restored on the way out of an error too
        raise RuntimeError("inside")
    if lib is not None:
        assert int(lib.scipy_openblas_get_num_threads()) == before


def test_fit_radii_shrinks_overlapping_tangents_until_they_fit() -> None:
    # Two right-angle corners 1 m apart: with 0.8 m radii each tangent is 0.8 m, 1.6 m on a 1 m edge.
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [4.0, 1.0]])
    fitted = fit_radii(ControlPolygon(pts, np.array([0.0, 0.8, 0.8, 0.0])), 0.3)
    assert fitted is not None
    tangents = fitted.radii_m[1:3] * math.tan(math.pi / 4)  # r·tan(θ/2), θ = 90°
    assert tangents.sum() <= 1.0 + 1e-12  # they fit on the 1 m edge
    assert tangents.sum() > 0.99  # shrunk no more than needed
    assert np.all(fitted.radii_m[1:3] >= 0.3)
    assert fitted.radii_m[1] == pytest.approx(fitted.radii_m[2])  # both in proportion
    # With a 0.5 m edge even r_min = 0.3 m overlaps (0.6 m of tangents): refused.
    tight = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 0.5], [4.0, 0.5]])
    assert fit_radii(ControlPolygon(tight, np.array([0.0, 0.8, 0.8, 0.0])), 0.3) is None
