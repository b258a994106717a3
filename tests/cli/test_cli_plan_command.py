"""`create-vc plan`: summary, plan file and figure, and one-line errors with exit code 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from create_vc.plan_file import load_plan


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "create_vc", *args], capture_output=True, text=True, timeout=120, check=False
    )


@pytest.fixture()
def mission_file(one_box: dict, write_mission) -> Path:
    return write_mission(one_box, "one-box.yaml")


@pytest.mark.slow
def test_plan_writes_the_plan_and_the_figure(mission_file: Path, tmp_path: Path) -> None:
    out, png = tmp_path / "plan.json", tmp_path / "plan.png"
    result = _run("plan", str(mission_file), "--out", str(out), "--plot", str(png), "--cost", "paper")
    assert result.returncode == 0, result.stderr
    assert "planned route" in result.stdout and "shortest route" in result.stdout
    assert "narrowest" in result.stdout and "certificate   : ok" in result.stdout
    plan = load_plan(out)
    assert plan.mission.name == "one-box" and plan.certificate["ok"] is True
    assert plan.raw["cost"] == "paper"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one-box.yaml", "plan.json", "plan.png"]


def test_bad_mission_is_one_line_exit_2(tmp_path: Path, one_box: dict, write_mission) -> None:
    one_box["robot"]["radius"] = -1
    bad = write_mission(one_box, "bad.yaml")
    out = tmp_path / "plan.json"
    result = _run("plan", str(bad), "--out", str(out))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("create-vc: error:") and "bad.yaml" in lines[0]
    assert "Traceback" not in result.stderr
    assert not out.exists()


def _main(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    """Run the console entry point in-process; (exit code, stdout, stderr)."""
    from create_vc.cli import main

    monkeypatch.setattr(sys, "argv", ["create-vc", *args])
    code = 0
    try:
        main()
    except SystemExit as stop:
        code = int(stop.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_unreachable_goal_is_one_line_exit_2(
    tmp_path: Path, one_box: dict, write_mission, monkeypatch, capsys
) -> None:
    one_box["world"]["obstacles"] = [[[2.0, 0.0], [2.2, 0.0], [2.2, 3.0], [2.0, 3.0]]]  # a wall across
    path = write_mission(one_box, "walled.yaml")
    code, _, err = _main(monkeypatch, capsys, "plan", str(path), "--out", str(tmp_path / "p.json"))
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and err.startswith("create-vc: error:")
    assert not (tmp_path / "p.json").exists()


def test_unknown_cost_and_missing_file_exit_2(
    mission_file: Path, tmp_path: Path, monkeypatch, capsys
) -> None:
    code, _, err = _main(monkeypatch, capsys, "plan", str(mission_file), "--cost", "cheapest")
    assert code == 2 and "--cost" in err and len(err.strip().splitlines()) == 1
    code, _, err = _main(monkeypatch, capsys, "plan", str(tmp_path / "nope.yaml"))
    assert code == 2 and "nope.yaml" in err and len(err.strip().splitlines()) == 1


def test_in_process_plan_prints_the_summary(mission_file: Path, monkeypatch, capsys) -> None:
    code, out, err = _main(monkeypatch, capsys, "plan", str(mission_file))
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0].startswith("one-box: exact cost")
    assert any(line.strip().startswith("planned route") for line in lines)
    assert any(line.strip().startswith("shortest route") for line in lines)


def test_bad_outputs_are_one_line_exit_2(mission_file: Path, tmp_path: Path, monkeypatch, capsys) -> None:
    code, _, err = _main(monkeypatch, capsys, "plan", str(mission_file), "--plot", str(tmp_path / "fig.xyz"))
    assert code == 2 and "fig.xyz" in err and len(err.strip().splitlines()) == 1
    code, _, err = _main(monkeypatch, capsys, "plan", str(mission_file), "--out", str(tmp_path))
    assert code == 2 and "cannot write the plan file" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one-box.yaml"]
