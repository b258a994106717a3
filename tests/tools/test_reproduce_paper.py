"""The paper reproduction as compute -> paper.json -> render, run end to end on one tiny mission."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # repo root, for `tools`

from create_vc.mission import load_mission, mission_from_dict  # noqa: E402
from create_vc.planner import plan_mission  # noqa: E402
from create_vc.safety import SafetyModel  # noqa: E402
from create_vc.scenarios import office_mission  # noqa: E402
from tools import paper_report, reproduce_paper  # noqa: E402

TINY_YAML = """\
name: tiny
robot: {model: create2, radius: 0.17, max_speed: 0.5, accel: 0.3, decel: 0.3, min_turn_radius: 0.3}
world:
  boundary: [[0, 0], [3, 0], [3, 2], [0, 2]]
  obstacles:
    - [[1.3, 0.7], [1.7, 0.7], [1.7, 1.3], [1.3, 1.3]]
start: {x: 0.4, y: 1.0, heading: 0}
goal: {x: 2.6, y: 1.0}
"""


@pytest.fixture(scope="module")
def computed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """One compute run on the tiny mission (coarse reference, two δ, short DWA): (mission file, out dir)."""
    tmp = tmp_path_factory.mktemp("paper")
    mission = tmp / "tiny.yaml"
    mission.write_text(TINY_YAML, encoding="utf-8")
    out = tmp / "out"
    argv = [
        "--out", str(out), "--missions", str(mission), "--table1", "tiny", "--experiment", "tiny",
        "--resolutions", "coarse", "--deltas", "1,4", "--dwa-timeout", "30", "--jobs", "1",
    ]  # fmt: skip
    assert reproduce_paper.main(argv) == 0
    return mission, out


@pytest.mark.slow
def test_compute_writes_the_numbers_and_the_note_shows_them(computed: tuple[Path, Path]) -> None:
    mission_file, out = computed
    data = paper_report.load_data(out / "paper.json")
    note = (out / "paper.md").read_text(encoding="utf-8")
    for figure in ("fig12_13_office.png", "fig14_15_dwa.png", "fig16_17_experiment.png"):
        assert (out / figure).stat().st_size > 1000

    # The data holds what the planner itself gives for the mission and for the office sweep.
    mission = load_mission(mission_file)  # the reproduction plans under the paper's model
    plan = plan_mission(mission, "exact", safety=SafetyModel.paper(mission.robot))
    vc = data["vc"]["tiny"]["exact"]
    assert vc["travel_time_s"] == pytest.approx(plan.trajectory.travel_time_s, rel=1e-9)
    assert vc["length_m"] == pytest.approx(plan.trajectory.length_m, rel=1e-9)
    office_m = mission_from_dict(office_mission(4.0), "office")
    office = plan_mission(office_m, "exact", safety=SafetyModel.paper(office_m.robot))
    assert [r["delta"] for r in data["office_sweep"]] == [1.0, 4.0]
    assert data["office_sweep"][1]["t_exact"] == pytest.approx(office.trajectory.travel_time_s, rel=1e-9)
    assert len(vc["path"]) >= 2 and vc["path"][0] == pytest.approx([0.4, 1.0], abs=1e-3)

    # Every table carries the computed numbers.
    assert f"| tiny | {vc['travel_time_s']:.1f} / {vc['length_m']:.2f} " in note  # Table 1
    for row in data["office_sweep"]:
        assert f"| {row['delta']:g} | {row['t_lmin']:.2f} | {row['t_exact']:.2f} |" in note
    for tr in data["experiment"]["trajectories"]:  # Table 2
        assert f"| {tr['label']} | {tr['length_m']:.2f} | {tr['travel_time_s']:.1f} |" in note
    ref = data["reference"]["tiny"]["coarse"]
    assert ref is not None and ref["found"]
    assert f"{ref['travel_time_s']:.2f} ({ref['length_m']:.2f} m)" in note
    plan_ms = data["vc"]["tiny"]["plan_time_s"] * 1000
    sg_ms = data["vc"]["tiny"]["speedgraph_plan_time_s"] * 1000
    assert f"| tiny | {plan_ms:.0f} ms | {sg_ms:.0f} ms | {ref['planning_time_s']:.1f} s |" in note
    # The speedgraph cost is reported beside exact, paper and the reference, and is never slower.
    sg = data["vc"]["tiny"]["speedgraph"]["travel_time_s"]
    assert sg <= vc["travel_time_s"] + 1e-9
    assert f"| {sg:.2f} | {ref['travel_time_s']:.2f} (" in note
    assert set(data["dwa"]["tiny"]) == {"goal", "navfn", "navfn-max"}
    ideal = data["runs"]["tiny"]["ideal"]
    assert ideal["returncode"] == 0
    assert f"reached, {ideal['travel_time']:.1f} s, error {ideal['truth_error']:.3f} m" in note
    for guide, run in data["dwa"]["tiny"].items():
        assert run["outcome"] in ("reached", "stuck", "collision", "timeout"), guide
        assert f"{run['outcome']}, {run['travel_time_s']:.1f} / {run['length_m']:.2f}" in note


@pytest.mark.slow
def test_render_only_uses_the_json_and_nothing_else(computed: tuple[Path, Path]) -> None:
    _, out = computed
    data = json.loads((out / "paper.json").read_text(encoding="utf-8"))
    data["vc"]["tiny"]["exact"]["travel_time_s"] = 123.456  # an edit only the JSON knows about
    (out / "paper.json").write_text(json.dumps(data), encoding="utf-8")
    (out / "paper.md").unlink()
    assert reproduce_paper.main(["--out", str(out), "--render-only"]) == 0
    note = (out / "paper.md").read_text(encoding="utf-8")
    assert "| tiny | 123.5 / " in note
    assert "123.46 (" in note  # the reference table's vc column


def test_render_refuses_a_file_of_another_schema(tmp_path: Path) -> None:
    path = tmp_path / "paper.json"
    path.write_text(json.dumps({"schema": "something-else"}), encoding="utf-8")
    with pytest.raises(ValueError, match="paper-data@1"):
        paper_report.load_data(path)


def test_vc_only_prints_the_costs_against_the_stored_reference(
    computed: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    mission_file, out = computed
    stored = json.loads((out / "paper.json").read_text(encoding="utf-8"))["reference"]["tiny"]["coarse"]
    capsys.readouterr()
    argv = ["--vc-only", "--out", str(out), "--missions", str(mission_file), "--repeat", "1"]
    assert reproduce_paper.main(argv) == 0
    row = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| tiny ")]
    assert len(row) == 1
    cells = [c.strip() for c in row[0].strip("|").split("|")]
    mission = load_mission(mission_file)
    plan = plan_mission(mission, "exact", safety=SafetyModel.paper(mission.robot))
    assert float(cells[1]) == pytest.approx(plan.trajectory.travel_time_s, abs=0.006)
    assert float(cells[4]) == pytest.approx(stored["travel_time_s"], abs=0.006)
    assert float(cells[5]) == pytest.approx(plan.trajectory.travel_time_s / stored["travel_time_s"], abs=6e-4)
    assert float(cells[3]) <= float(cells[1])  # speedgraph never slower than exact
    assert cells[-1] == "yes"


def test_vc_only_refuses_reference_times_it_cannot_read(tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as stop:
        reproduce_paper.main(["--vc-only", "--out", str(tmp_path), "--reference-times", "cluster_ii=fast"])
    assert stop.value.code == 2
