"""Bad input is exit 2 in one line, never a traceback: nesting, huge numbers, folders, oversized files."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from create_vc.cli import main
from create_vc.files import MAX_PLAN_BYTES
from tests.executive.test_executive_simruns import mission_paths, planned

MISSION = mission_paths()[-2]  # the embedded two-box room (Create 2)


def cli(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    monkeypatch.setattr(sys, "argv", ["create-vc", *args])
    with pytest.raises(SystemExit) as exit_info:
        main()
    code = exit_info.value.code
    return (0 if code is None else int(code)), capsys.readouterr().err


def _one_line_exit_2(code: int, err: str, *words: str) -> None:
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for word in words:
        assert word in err, err


@pytest.fixture(scope="module")
def plan_data() -> dict:
    return planned(str(MISSION))[1]


def test_deeply_nested_plan_json(monkeypatch, capsys, tmp_path: Path) -> None:
    path = tmp_path / "deep.json"
    path.write_text('{"format": "create-vc/plan@1", "x": ' + "[" * 100000 + "]" * 100000 + "}")
    code, err = cli(monkeypatch, capsys, "run", str(path), "--sim", "--quiet")
    _one_line_exit_2(code, err, str(path), "nested")


def test_5000_digit_integer_in_a_plan(monkeypatch, capsys, tmp_path: Path, plan_data: dict) -> None:
    text = json.dumps(plan_data).replace('"travel_time": ', '"travel_time": ' + "9" * 5000 + ", \"_\": ", 1)
    path = tmp_path / "huge.json"
    path.write_text(text)
    code, err = cli(monkeypatch, capsys, "run", str(path), "--sim", "--quiet")
    _one_line_exit_2(code, err, str(path), "digits")


def test_300_digit_integer_in_a_float_field(monkeypatch, capsys, tmp_path: Path, plan_data: dict) -> None:
    data = json.loads(json.dumps(plan_data))
    data["mission"]["robot"]["decel"] = 10**320  # fits the digit limit, overflows a float
    path = tmp_path / "overflow.json"
    path.write_text(json.dumps(data))
    code, err = cli(monkeypatch, capsys, "run", str(path), "--sim", "--quiet")
    _one_line_exit_2(code, err, str(path), "decel")


def test_log_naming_a_folder(monkeypatch, capsys, tmp_path: Path) -> None:
    code, err = cli(monkeypatch, capsys, "run", str(MISSION), "--sim", "--quiet", "--log", str(tmp_path))
    _one_line_exit_2(code, err, "--log", "folder")


def test_oversized_plan_is_refused_before_parsing(monkeypatch, capsys, tmp_path: Path) -> None:
    path = tmp_path / "big.json"
    with open(path, "wb") as stream:  # not even JSON: the size alone refuses it, nothing is parsed
        stream.truncate(MAX_PLAN_BYTES + 1)
    code, err = cli(monkeypatch, capsys, "run", str(path), "--sim", "--quiet")
    _one_line_exit_2(code, err, str(path), "too big")


def test_45_mb_plan(monkeypatch, capsys, tmp_path: Path, plan_data: dict) -> None:
    data = json.loads(json.dumps(plan_data))
    rows = data["samples"]
    data["samples"] = rows * (45_000_000 // max(1, len(json.dumps(rows))) + 1)
    path = tmp_path / "45mb.json"
    path.write_text(json.dumps(data))
    assert path.stat().st_size > 45_000_000
    code, err = cli(monkeypatch, capsys, "run", str(path), "--sim", "--quiet")
    _one_line_exit_2(code, err, "too big", "MB")


def test_mission_limits(monkeypatch, capsys, tmp_path: Path) -> None:
    deep = tmp_path / "deep.yaml"
    deep.write_text("robot: " + "[" * 5000 + "]" * 5000 + "\n")
    code, err = cli(monkeypatch, capsys, "plan", str(deep))
    _one_line_exit_2(code, err, str(deep), "nested")
    huge = tmp_path / "huge.yaml"
    huge.write_text(Path(MISSION).read_text().replace("decel: 0.1", "decel: " + "1" * 5000, 1))
    code, err = cli(monkeypatch, capsys, "plan", str(huge))
    _one_line_exit_2(code, err, str(huge), "digits")
    block = tmp_path / "block.yaml"
    block.write_text("robot:\n" + "".join("  " * i + "- \n" for i in range(1, 3000)))
    code, err = cli(monkeypatch, capsys, "plan", str(block))
    _one_line_exit_2(code, err, str(block))
