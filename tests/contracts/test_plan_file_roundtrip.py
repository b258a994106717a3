"""Plan files: the JSON contract, a round trip through load_plan, atomic writes, validation errors."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from create_vc.errors import InputError
from create_vc.geometry import ArcSegment, LineSegment, TurnInPlace
from create_vc.mission import mission_from_dict
from create_vc.plan_file import PLAN_FORMAT, load_plan, plan_from_dict, plan_to_dict, write_atomic, write_plan
from create_vc.planner import plan_mission
from tests.support.missions import robot_dict
from tests.support.plan_check import check_samples, check_states, check_trajectory

MISSION = {
    "name": "box-room",
    "robot": robot_dict("create2"),
    "world": {
        "boundary": [[0, 0], [4, 0], [4, 3], [0, 3]],
        "obstacles": [[[1, 1], [1.6, 1], [1.6, 2], [1, 2]]],
    },
    "start": {"x": 0.4, "y": 0.4, "heading": 90},
    "goal": {"x": 3.6, "y": 2.6, "heading": 0},
}


@pytest.fixture(scope="module")
def plan():
    return plan_mission(mission_from_dict(copy.deepcopy(MISSION), "box-room.yaml"))


def test_plan_dict_has_the_contract_keys(plan) -> None:
    data = plan_to_dict(plan)
    assert data["format"] == PLAN_FORMAT
    for key in (
        "mission",
        "travel_time",
        "length",
        "max_speed",
        "mean_speed",
        "route",
        "segments",
        "samples",
    ):
        assert key in data
    assert data["certificate"]["ok"] is True
    assert {s["kind"] for s in data["segments"]} <= {"line", "arc", "turn"}
    assert data["segments"][0]["kind"] == "turn"  # the start heading (90°) is not the first segment's
    samples = np.array(data["samples"])
    assert samples[0, 0] == 0.0 and samples[0, 4] == 0.0 and samples[-1, 4] == 0.0
    assert np.max(np.diff(samples[:, 0])) <= 0.05 + 1e-9
    assert data["travel_time"] == pytest.approx(samples[-1, 0], abs=1e-6)
    json.dumps(data, allow_nan=False)  # strictly JSON


def test_round_trip(plan, tmp_path: Path) -> None:
    path = tmp_path / "plan.json"
    write_plan(plan, path)
    loaded = load_plan(path)
    assert loaded.mission.robot == plan.mission.robot
    assert loaded.mission.world == plan.mission.world
    assert loaded.mission.goal.heading_rad == pytest.approx(0.0)
    assert loaded.travel_time_s == pytest.approx(plan.trajectory.travel_time_s, abs=1e-6)
    assert loaded.length_m == pytest.approx(plan.trajectory.length_m, abs=1e-6)
    assert len(loaded.segments) == len(plan.trajectory.segments)
    for a, b in zip(loaded.segments, plan.trajectory.segments, strict=True):
        assert type(a) is type(b)
        if isinstance(a, ArcSegment):
            assert a.radius_m == pytest.approx(b.radius_m, abs=1e-6)
            assert a.sweep_rad == pytest.approx(b.sweep_rad, abs=1e-6)
        elif isinstance(a, LineSegment):
            np.testing.assert_allclose(a.end, b.end, atol=1e-6)
        else:
            assert isinstance(a, TurnInPlace)
            assert a.sweep_rad == pytest.approx(b.sweep_rad, abs=1e-6)
    np.testing.assert_allclose(loaded.samples, plan.trajectory.sample(0.05), atol=2e-6)
    assert loaded.route == tuple(tuple(round(c, 6) for c in p) for p in plan.route_points)
    assert loaded.certificate["ok"] is True


def test_rebuilt_geometry_matches_the_samples(plan, tmp_path: Path) -> None:
    # The executive rebuilds the path from the segments: the sampled positions lie on it.
    path = tmp_path / "plan.json"
    write_plan(plan, path)
    loaded = load_plan(path)
    drive = [g for g in loaded.segments if not isinstance(g, TurnInPlace)]
    pts = np.concatenate(
        [g.point_at(np.linspace(0, g.length_m, max(2, int(g.length_m / 0.002)))) for g in drive]
    )
    for x, y in loaded.samples[::7, 1:3]:
        assert np.min(np.hypot(pts[:, 0] - x, pts[:, 1] - y)) < 2e-3


def test_failed_write_leaves_no_partial_file(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    target.write_text("old contents")

    def explode(stream) -> None:
        stream.write(b"{ half a plan")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError):
        write_atomic(target, explode)
    assert target.read_text() == "old contents"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_unwritable_destination_is_an_input_error(plan, tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot write the plan file"):
        write_plan(plan, tmp_path / "no-such-dir" / "plan.json")


def _valid(plan) -> dict:
    return json.loads(json.dumps(plan_to_dict(plan)))


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.update(format="create-vc/plan@0"), "format"),
        (lambda d: d.pop("samples"), "samples: missing"),
        (lambda d: d["segments"][1].update(kind="spiral"), r"segments\[1\]\.kind"),
        (lambda d: d["segments"][2].update(radius=-1.0), r"segments\[2\]"),
        (lambda d: d["samples"][3].__setitem__(0, "soon"), r"samples\[3\]\[0\]"),
        (lambda d: d["samples"].pop(5), r"samples\[5\]: more than 0.05 s"),
        (lambda d: d["certificate"].update(ok=False), "certificate.ok"),
        (lambda d: d["mission"]["robot"].update(radius=-0.1), "mission"),
        (lambda d: d["segments"].pop(2), r"segments\[2\]: does not start where"),
        (lambda d: d.update(travel_time=1.0), "travel_time"),
        (
            lambda d: d["samples"][40].__setitem__(1, d["samples"][40][1] + 0.5),
            r"samples\[40\]: .* off the path",
        ),
        (lambda d: d["mission"]["start"].update(x=0.5), "does not start at the mission's start"),
    ],
)
def test_invalid_plan_data_names_the_field(plan, mutate, message) -> None:
    data = _valid(plan)
    mutate(data)
    with pytest.raises(InputError, match=message) as info:
        plan_from_dict(data, "bad.json")
    assert str(info.value).startswith("bad.json")
    assert "\n" not in str(info.value)


def test_not_json_is_a_one_line_error(tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{"format": ')
    with pytest.raises(InputError, match=r"broken.json: line 1, column \d+: not valid JSON"):
        load_plan(path)
    with pytest.raises(InputError, match="cannot read"):
        load_plan(tmp_path / "missing.json")


def test_headings_in_the_file_are_radians(plan) -> None:
    data = plan_to_dict(plan)
    turn = data["segments"][0]
    assert turn["start_heading"] == pytest.approx(math.pi / 2, abs=1e-6)


def _paths(data, prefix=()):
    """Every (path to a value) in nested dicts/lists, for mutation."""
    yield prefix
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data[:6]):
            yield from _paths(v, (*prefix, i))


WEIRD = [None, "x", -1, 0, 1e308, float("nan"), [], {}, [1, 2, 3], True, {"kind": "arc"}]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(choice=st.integers(0, 10**6), weird=st.sampled_from(WEIRD))
def test_mutated_plan_data_is_an_input_error_or_loads(plan, choice, weird) -> None:
    data = _valid(plan)
    paths = [p for p in _paths(data) if p]
    path = paths[choice % len(paths)]
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = copy.deepcopy(weird)
    try:
        loaded = plan_from_dict(data, "fuzz.json")
    except InputError as error:
        assert str(error).startswith("fuzz.json") and "\n" not in str(error)
    else:
        assert loaded.samples.shape[1] == 5


def test_loaded_segments_reprofile_to_the_same_plan(plan, tmp_path: Path) -> None:
    from create_vc.planner.trajectory import certify, trajectory_from_segments
    from create_vc.planner.workspace import Workspace

    path = tmp_path / "plan.json"
    write_plan(plan, path)
    loaded = load_plan(path)
    ws = Workspace.from_mission(loaded.mission)
    assert loaded.safety == plan.safety  # the model the plan was certified under, read back
    tr = trajectory_from_segments(list(loaded.segments), ws, loaded.mission.robot, safety=loaded.safety)
    assert tr.travel_time_s == pytest.approx(loaded.travel_time_s, abs=1e-3)
    # certify is not enforced on a re-profiled geometry, so it can fail here; the independent check too.
    assert certify(tr, ws, loaded.mission.robot, safety=loaded.safety).ok
    check = check_trajectory(loaded.mission, tr, loaded.safety)
    assert check.ok, check.violations


def test_the_file_samples_pass_the_independent_check(plan, tmp_path: Path) -> None:
    # What the executive follows: the file's own rounded samples, with exact clearance from shapely.
    path = tmp_path / "plan.json"
    write_plan(plan, path)
    loaded = load_plan(path)
    gap, found = check_samples(loaded.mission, loaded.samples)
    found += check_states(loaded.mission, loaded.samples, rounding=1e-6, safety=loaded.safety)[4]
    assert gap <= 0.05 + 1e-9
    assert not found, found
