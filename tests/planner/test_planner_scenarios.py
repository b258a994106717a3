"""The paper's scenarios: every plan certifies, exact ≤ paper, and the office δ sweep of Fig. 13."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from create_vc import scenarios
from create_vc.errors import PlanningError
from create_vc.mission import load_mission, mission_from_dict
from create_vc.planner import plan_mission, shortcut_trajectory
from create_vc.planner.clearance import PathClearance
from create_vc.planner.trajectory import build_trajectory
from create_vc.planner.vcgraph import plan_routes
from create_vc.planner.workspace import Workspace
from create_vc.safety import SafetyModel
from tests.support.plan_check import check_trajectory

MISSION_DIR = Path(__file__).resolve().parents[2] / "missions"
MISSION_FILES = sorted(p.stem for p in MISSION_DIR.glob("*.yaml"))


def test_the_paper_missions_are_all_there() -> None:
    assert {"paper_experiment", "office", "cluster_i", "cluster_ii", "city_blocks"} <= set(MISSION_FILES)


@pytest.fixture(scope="module", params=MISSION_FILES)
def planned(request):
    mission = load_mission(MISSION_DIR / f"{request.param}.yaml")
    exact = plan_mission(mission, "exact")
    return exact, plan_mission(mission, "paper", safety=exact.safety)  # the same model: exact ≤ paper


def test_scenario_plans_certify_and_exact_is_not_slower(planned) -> None:
    exact, paper = planned
    for plan in (exact, paper):
        cert = plan.certificate
        assert cert.ok, cert.violations
        assert cert.min_braking_margin >= -1e-9
        assert cert.max_curvature_ratio <= 1 + 1e-6
        samples = plan.trajectory.sample()
        assert samples[0, 4] == 0.0 and samples[-1, 4] == 0.0
        assert np.max(np.diff(samples[:, 0])) <= 0.05 + 1e-12
        # independent of the planner's certify, under the model the plan was certified with
        check = check_trajectory(plan.mission, plan.trajectory, plan.safety)
        assert check.ok, check.violations
    assert exact.trajectory.travel_time_s <= paper.trajectory.travel_time_s + 1e-9
    if exact.shortest is None:
        assert_shortest_has_no_room(exact)
    else:
        assert exact.trajectory.travel_time_s <= exact.shortest.travel_time_s + 1e-9


def assert_shortest_has_no_room(plan) -> None:
    """A plan without a realized shortest route: that route is drivable with perfect localization (the
    paper's model) but not under the plan's model, whose margin m(s) outgrows its narrow passage."""
    m, route = plan.mission, plan.shortest_route
    assert route is not None and plan.safety is not None and plan.safety.margin_per_m > 0.0
    args = (route.polyline, plan.workspace, m.robot, m.start.heading_rad, m.goal.heading_rad)
    build_trajectory(*args, safety=SafetyModel.paper(m.robot))
    with pytest.raises(PlanningError):
        build_trajectory(*args, safety=plan.safety)


def test_paper_experiment_is_close_to_the_paper() -> None:
    # Table 2: the vc path took 26 s at 0.26 m/s, the shortest path 45 s at 0.08 m/s. The paper assumes
    # perfect localization, so its figures are reproduced under its own safety model.
    mission = load_mission(MISSION_DIR / "paper_experiment.yaml")
    plan = plan_mission(mission, safety=SafetyModel.paper(mission.robot))
    assert plan.trajectory.travel_time_s == pytest.approx(26.0, rel=0.15)
    assert plan.shortest is not None
    assert plan.shortest.travel_time_s == pytest.approx(45.0, rel=0.15)
    assert plan.shortest.travel_time_s > 1.5 * plan.trajectory.travel_time_s


def _uses_upper(path_xy, data) -> bool:
    """True when the path passes the table (obstacle 0) above it, judged over the table's x range."""
    table = np.asarray(data["world"]["obstacles"][0])
    x0, x1 = table[:, 0].min(), table[:, 0].max()
    mid_y = 0.5 * (table[:, 1].min() + table[:, 1].max())
    p = np.asarray(path_xy)[:, :2]
    alongside = (p[:, 0] > x0) & (p[:, 0] < x1)
    return bool(np.mean(p[alongside, 1]) > mid_y)


def _best_time_by_passage(data) -> tuple[float, float]:
    """Fastest realized travel time through the upper and through the lower passage (all candidates).

    Each candidate is realized as ``exact`` realizes its winner: the plain trajectory, then its
    time-saving shortcuts if they are faster.
    """
    mission = mission_from_dict(data, "office.yaml")
    ws = Workspace.from_mission(mission)
    fast = PathClearance(ws)
    routes = plan_routes(ws, mission.start, mission.goal)
    best = {True: np.inf, False: np.inf}
    for r in routes.candidates:
        plain = build_trajectory(r.polyline, fast, mission.robot, mission.start.heading_rad)
        t = shortcut_trajectory(r, plain, mission, fast, ws).travel_time_s
        up = _uses_upper(r.polyline, data)
        best[up] = min(best[up], t)
    return best[True], best[False]


def test_office_sweep_switches_to_the_upper_passage_once_it_is_faster() -> None:
    ratios, upper = [], []
    deltas = (1.0, 2.0, 2.5, 3.0, 3.4, 4.0, 5.0)
    for delta in deltas:
        data = scenarios.office_mission(delta)
        mission = mission_from_dict(data, "office.yaml")
        plan = plan_mission(mission, safety=SafetyModel.paper(mission.robot))  # Fig. 13: the paper's model
        assert plan.certificate.ok
        assert plan.shortest is not None and not _uses_upper(plan.shortest.pose_at_s(plan.shortest.s), data)
        t_up, t_low = _best_time_by_passage(data)
        chosen_upper = _uses_upper(plan.trajectory.pose_at_s(plan.trajectory.s), data)
        # The planner takes whichever passage is faster, at that passage's best realized time.
        assert chosen_upper == (t_up < t_low)
        assert plan.trajectory.travel_time_s == pytest.approx(min(t_up, t_low), rel=1e-9)
        ratios.append(plan.trajectory.travel_time_s / plan.shortest.travel_time_s)
        upper.append(chosen_upper)
    # Fig. 13: t(vc)/t(l_min) is 1 while the lower passage wins, then falls as the upper one widens.
    assert not upper[0] and upper[-1]
    switch = upper.index(True)
    assert all(upper[switch:])
    assert all(r == pytest.approx(1.0) for r in ratios[:switch])
    assert all(b < a + 1e-9 for a, b in zip(ratios[switch - 1 :], ratios[switch:], strict=False))
    assert ratios[-1] < 0.97
    # The paper finds the switch near δ = 3 (lower passage for 1 ≤ δ ≤ 3).
    assert 2.0 < deltas[switch] <= 4.0
