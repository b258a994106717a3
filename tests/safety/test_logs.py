"""Every run log is complete: a summary line last, an event for every stop reason, the stop commands."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from create_vc.cli import main
from tests.executive.test_executive_simruns import mission_paths

MISSION = next(p for p in mission_paths() if "two-boxes" in str(p))


def run_logged(monkeypatch, capsys, tmp_path: Path, *opts: str) -> tuple[int, str, list[dict]]:
    log = tmp_path / "run.jsonl"
    argv = ["create-vc", "run", str(MISSION), "--sim", "--quiet", "--log", str(log), *opts]
    monkeypatch.setattr(sys, "argv", argv)
    with pytest.raises(SystemExit) as exit_info:
        main()
    code = exit_info.value.code
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    return (0 if code is None else int(code)), capsys.readouterr().err, lines


def _events(lines: list[dict]) -> list[dict]:
    return [line for line in lines if line["kind"] == "event"]


def test_goal_run_ends_with_the_summary_after_the_truth(monkeypatch, capsys, tmp_path: Path) -> None:
    code, err, lines = run_logged(monkeypatch, capsys, tmp_path)
    assert code == 0, err
    assert lines[-1]["kind"] == "summary" and lines[-1]["exit_code"] == 0
    assert any(line["kind"] == "truth" for line in lines)
    stop = lines[-1]["stop"]
    assert stop["confirmed"] is True and any(step["step"] == "stop_confirmed" for step in stop["steps"])


def test_battery_refusal_has_a_summary(monkeypatch, capsys, tmp_path: Path) -> None:
    code, err, lines = run_logged(monkeypatch, capsys, tmp_path, "--sim-opts", "battery_charge=60")
    assert code == 3 and "battery" in err and err.count("\n") == 1, err
    assert lines[0]["kind"] == "header"
    assert lines[-1]["kind"] == "summary" and lines[-1]["exit_code"] == 3 and "battery" in lines[-1]["reason"]
    assert any(e["event"] == "stop" and e["code"] == "refused" for e in _events(lines))


def test_no_answer_at_connect_has_a_summary(monkeypatch, capsys, tmp_path: Path) -> None:
    # The robot listens at 115200; asked at 57600 explicitly, the driver searches no other rate.
    code, err, lines = run_logged(monkeypatch, capsys, tmp_path, "--baud", "57600")
    assert code == 3 and err.count("\n") == 1, err
    summary = lines[-1]
    assert summary["kind"] == "summary" and summary["exit_code"] == 3 and summary["stop_code"] == "refused"


def test_stream_loss_logs_its_stop_event_and_the_stop_commands(monkeypatch, capsys, tmp_path: Path) -> None:
    code, err, lines = run_logged(monkeypatch, capsys, tmp_path, "--sim-opts", "stop_stream_at=5")
    assert code == 1 and "lost sensor stream" in err, err
    events = _events(lines)
    stop = [e for e in events if e["event"] == "fault"]
    assert stop and stop[0]["code"] == "stream" and "lost sensor stream" in stop[0]["detail"]
    assert any(e["event"] == "stop_command" for e in events)
    # The stop is confirmed from a frame of a restarted stream (the old one stopped at 5 s).
    summary = lines[-1]
    assert summary["kind"] == "summary" and summary["stop_code"] == "stream"
    assert summary["stop"]["confirmed"] is True


@pytest.mark.parametrize("fault", ["cliff_at=4", "wheel_drop_at=4"])
def test_every_fault_stop_has_an_event(monkeypatch, capsys, tmp_path: Path, fault: str) -> None:
    code, err, lines = run_logged(monkeypatch, capsys, tmp_path, "--sim-opts", fault)
    assert code == 1, err
    events = _events(lines)
    assert any(e["event"] in ("fault", "stop") for e in events)
    assert any(e["event"] == "stop_command" for e in events)
    assert lines[-1]["kind"] == "summary" and lines[-1]["stop"]["confirmed"] is True
