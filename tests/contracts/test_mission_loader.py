"""Mission loader: valid files load in SI units; every bad input is one line naming file, field, problem."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
import yaml

from create_vc.errors import InputError
from create_vc.mission import Mission, load_mission, mission_from_dict, mission_to_dict

GOOD = {
    "name": "box",
    "robot": {"model": "create1", "radius": 0.17, "max_speed": 0.5, "accel": 0.1, "decel": 0.1,
              "min_turn_radius": 0.3},
    "world": {"boundary": [[0, 0], [4, 0], [4, 3], [0, 3]],
              "obstacles": [[[1, 1], [1.6, 1], [1.6, 2], [1, 2]], [[2.5, 1], [3, 1], [3, 2], [2.5, 2]]]},
    "start": {"x": 0.4, "y": 0.4, "heading": 90},
    "goal": {"x": 3.6, "y": 2.6},
}


def write(tmp_path: Path, data: object, name: str = "m.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return path


def variant(edit) -> dict:
    data = copy.deepcopy(GOOD)
    edit(data)
    return data


def test_good_mission_loads_with_defaults_and_radians(tmp_path: Path) -> None:
    mission = load_mission(write(tmp_path, GOOD))
    assert isinstance(mission, Mission)
    assert mission.name == "box"
    assert mission.robot.model == "create1"
    assert mission.robot.reaction_time_s == 0.0
    assert mission.robot.safety_margin_m == 0.0
    assert mission.robot.max_lateral_accel_mps2 is None
    assert mission.start.heading_rad == pytest.approx(math.pi / 2)
    assert mission.goal.heading_rad is None
    assert mission.world.obstacles[0] == ((1.0, 1.0), (1.6, 1.0), (1.6, 2.0), (1.0, 2.0))


def test_default_model_and_name(tmp_path: Path) -> None:
    data = variant(lambda d: (d["robot"].pop("model"), d.pop("name")))
    mission = load_mission(write(tmp_path, data, "office_a.yaml"))
    assert mission.robot.model == "create2"
    assert mission.name == "office_a"


def test_round_trip_through_dict(tmp_path: Path) -> None:
    data = variant(lambda d: d["robot"].update(reaction_time=0.2, safety_margin=0.05, max_lateral_accel=0.5))
    mission = load_mission(write(tmp_path, data))
    again = mission_from_dict(yaml.safe_load(yaml.safe_dump(mission_to_dict(mission))), mission.source)
    assert again == mission


def test_touching_and_overlapping_obstacles_are_accepted(tmp_path: Path) -> None:
    data = variant(lambda d: d["world"]["obstacles"].extend([
        [[1.6, 1], [2.0, 1], [2.0, 1.5], [1.6, 1.5]],  # touches obstacle 0 along an edge
        [[1.5, 1.8], [2.2, 1.8], [2.2, 2.1], [1.5, 2.1]],  # overlaps obstacle 0
        [[3.5, 0], [4, 0], [4, 0.3]],  # touches the boundary
    ]))
    assert len(load_mission(write(tmp_path, data)).world.obstacles) == 5


def error_of(tmp_path: Path, data: object) -> str:
    path = write(tmp_path, data)
    with pytest.raises(InputError) as info:
        load_mission(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    return message


CASES = [
    ("missing field", lambda d: d["robot"].pop("decel"), "robot.decel", "missing"),
    ("missing world", lambda d: d.pop("world"), "world", "missing"),
    ("wrong type", lambda d: d["robot"].update(radius="big"), "robot.radius", "expected a number"),
    ("bool is not a number", lambda d: d["start"].update(x=True), "start.x", "expected a number"),
    ("bad point", lambda d: d["world"]["obstacles"][1].__setitem__(1, [3, "a"]), "world.obstacles[1][1][1]",
     "expected a number"),
    ("point arity", lambda d: d["world"]["obstacles"][1].__setitem__(2, [3]), "world.obstacles[1][2]",
     "expected a point"),
    ("non-simple", lambda d: d["world"]["obstacles"].append([[1, 2.2], [2, 2.8], [2, 2.2], [1, 2.8]]),
     "world.obstacles[2]", "not a simple polygon"),
    ("too few vertices", lambda d: d["world"]["obstacles"].append([[1, 2.2], [2, 2.8], [1, 2.2]]),
     "world.obstacles[2]", "at least 3"),
    ("outside", lambda d: d["world"]["obstacles"].append([[5, 5], [6, 5], [6, 6]]), "world.obstacles[2]",
     "outside world.boundary"),
    ("partly outside", lambda d: d["world"]["obstacles"].append([[3.5, 2.5], [4.5, 2.5], [4.5, 2.9]]),
     "world.obstacles[2]", "extends outside world.boundary"),
    ("start inside obstacle", lambda d: d["start"].update(x=1.3, y=1.5), "start",
     "inside world.obstacles[0]"),
    ("goal too close", lambda d: d["goal"].update(x=3.1, y=1.5), "goal", "closer than the robot radius"),
    ("goal near wall", lambda d: d["goal"].update(x=3.9, y=2.6), "goal", "from world.boundary"),
    ("start outside", lambda d: d["start"].update(x=-1), "start", "outside world.boundary"),
    ("too fast", lambda d: d["robot"].update(max_speed=0.6), "robot.max_speed", "firmware limit"),
    ("decel zero", lambda d: d["robot"].update(decel=0), "robot.decel", "must be > 0"),
    ("accel negative", lambda d: d["robot"].update(accel=-0.1), "robot.accel", "must be > 0"),
    ("radius zero", lambda d: d["robot"].update(radius=0), "robot.radius", "must be > 0"),
    ("negative margin", lambda d: d["robot"].update(safety_margin=-0.01), "robot.safety_margin", ">= 0"),
    ("bad model", lambda d: d["robot"].update(model="roomba"), "robot.model", "create1 or create2"),
    ("unknown key", lambda d: d["robot"].update(maxspeed=0.3), "robot.maxspeed", "unknown key"),
    ("unknown top key", lambda d: d.update(obstacles=[]), "obstacles", "unknown key"),
    ("same place", lambda d: d["goal"].update(x=0.4, y=0.4), "goal", "nothing to plan"),
    ("nan", lambda d: d["goal"].update(heading=float("nan")), "goal.heading", "finite"),
]


@pytest.mark.parametrize("edit, field, problem", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_field_is_named(tmp_path: Path, edit, field: str, problem: str) -> None:
    message = error_of(tmp_path, variant(edit))
    assert f": {field}: " in message
    assert problem in message


def test_unknown_key_suggests_the_right_one(tmp_path: Path) -> None:
    message = error_of(tmp_path, variant(lambda d: d["robot"].update(max_sped=0.3)))
    assert "did you mean 'max_speed'" in message


def test_yaml_syntax_error_has_line_number(tmp_path: Path) -> None:
    message = error_of(tmp_path, "robot:\n  radius: 0.17\n  accel: [0.1\nworld: {}\n")
    assert "YAML syntax error" in message
    assert "line " in message


def test_empty_and_non_mapping_files(tmp_path: Path) -> None:
    assert "empty mission file" in error_of(tmp_path, "")
    assert "expected a mapping" in error_of(tmp_path, "- 1\n- 2\n")


def test_missing_file() -> None:
    with pytest.raises(InputError, match="no-such.yaml: cannot read"):
        load_mission("/nonexistent/no-such.yaml")


def test_mission_from_dict_uses_source_name() -> None:
    with pytest.raises(InputError, match=r"^<web>: robot.radius: missing"):
        mission_from_dict(variant(lambda d: d["robot"].pop("radius")), "<web>")
