"""The example missions in missions/: valid, in sync with create_vc.scenarios, and they show the effect
of the paper figure they rebuild."""

from __future__ import annotations

from pathlib import Path

import pytest

from create_vc.mission import load_mission, mission_from_dict
from create_vc.planner.vcgraph import plan_routes
from create_vc.planner.workspace import Workspace
from create_vc.safety import SafetyModel
from create_vc.scenarios import all_missions, office_mission, write_missions

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
NAMES = list(all_missions())


@pytest.mark.parametrize("name", NAMES)
def test_mission_file_loads_and_matches_its_generator(name: str) -> None:
    path = MISSIONS / f"{name}.yaml"
    mission = load_mission(path)
    generated = mission_from_dict(all_missions()[name][0], str(path))
    assert mission == generated
    header = path.read_text().splitlines()[0]
    assert header.startswith("# Fig. ")


def test_files_are_exactly_what_write_missions_writes(tmp_path: Path) -> None:
    for written in write_missions(tmp_path):
        assert written.read_text() == (MISSIONS / written.name).read_text(), f"{written.name} drifted"


def routes_of(name: str):
    mission = load_mission(MISSIONS / f"{name}.yaml")
    return mission, plan_routes(Workspace.from_mission(mission), mission.start, mission.goal)


@pytest.mark.parametrize("name", NAMES)
def test_vc_route_is_wider_and_longer_than_the_shortest(name: str) -> None:
    _, routes = routes_of(name)
    fast = min(routes.candidates, key=lambda r: r.time_estimate_s)
    assert fast.narrowest_clearance_m > routes.shortest.narrowest_clearance_m + 0.05
    assert fast.length_m > routes.shortest.length_m
    assert fast.time_estimate_s < routes.shortest.time_estimate_s


def test_paper_experiment_corridor_and_detour() -> None:
    _, routes = routes_of("paper_experiment")
    assert routes.shortest.narrowest_clearance_m == pytest.approx(0.41 / 2 - 0.17, abs=1e-6)
    assert routes.paper.narrowest_clearance_m > 0.4
    assert routes.paper.length_m > 1.6 * routes.shortest.length_m


def test_paper_experiment_times_are_near_the_papers() -> None:
    from create_vc.planner import plan_mission

    mission = load_mission(MISSIONS / "paper_experiment.yaml")
    plan = plan_mission(mission, "paper")
    # Paper, Table 2: vc path 26 s at 0.26 m/s; shortest path 45 s at 0.08 m/s.
    assert 22.0 < plan.trajectory.travel_time_s < 30.0
    assert 0.22 < plan.trajectory.mean_speed_mps < 0.30
    assert plan.shortest is not None
    assert 38.0 < plan.shortest.travel_time_s < 52.0
    assert plan.shortest.mean_speed_mps < 0.11


@pytest.mark.parametrize("delta, upper", [(1.5, False), (2.5, False), (4.0, True), (5.0, True)])
def test_office_route_switches_to_the_upper_passage_as_it_widens(delta: float, upper: bool) -> None:
    from create_vc.planner import plan_mission

    data = office_mission(delta)
    mission = mission_from_dict(data, f"office({delta})")
    # The paper's Fig. 13 sweep, under the paper's model (perfect localization).
    plan = plan_mission(mission, "exact", safety=SafetyModel.paper(mission.robot))
    table_top = 0.51 + 3.5
    assert (plan.route.polyline[:, 1].max() > table_top) == upper
    assert plan.shortest is not None
    assert plan.trajectory.travel_time_s <= plan.shortest.travel_time_s + 1e-9


def test_office_rejects_delta_below_one() -> None:
    with pytest.raises(ValueError):
        office_mission(0.9)
