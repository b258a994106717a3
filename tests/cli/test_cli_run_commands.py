"""`create-vc run` and `create-vc report` end to end on the simulator, and their bad-input errors."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from create_vc.cli import main
from tests.executive.test_executive_simruns import mission_paths, planned


def cli(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], *args: str
) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["create-vc", *args])
    with pytest.raises(SystemExit) as exit_info:
        main()
    out = capsys.readouterr()
    code = exit_info.value.code
    return (0 if code is None else int(code)), out.out, out.err


MISSION = mission_paths()[-2]  # the embedded two-box room (Create 2)


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from create_vc.plan_file import write_atomic

    _, plan, _ = planned(str(MISSION))
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    text = json.dumps(plan).encode()
    write_atomic(path, lambda stream: stream.write(text), "plan file")
    return path


@pytest.mark.slow
def test_run_a_plan_file_on_the_sim_then_report(monkeypatch, capsys, tmp_path: Path, plan_file: Path) -> None:
    log = tmp_path / "run.jsonl"
    code, out, err = cli(monkeypatch, capsys, "run", str(plan_file), "--sim", "--log", str(log))
    assert code == 0, err
    assert "goal reached" in out and "ground truth" in out
    assert "ETA" in err  # the plain progress lines on a non-tty
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    kinds = [line["kind"] for line in lines]
    assert kinds[0] == "header" and "step" in kinds and "summary" in kinds and "truth" in kinds
    assert kinds[-1] == "summary"  # issue 12: the summary is the last line, after the simulator's truth
    step = next(line for line in lines if line["kind"] == "step" and line["phase"] == "track")
    assert {
        "t",
        "pose",
        "s",
        "ref",
        "lateral_error",
        "heading_error",
        "v_cmd",
        "kappa_cmd",
        "cmd",
    } <= step.keys()
    png = tmp_path / "report.png"
    code, out, err = cli(monkeypatch, capsys, "report", str(log), "--plot", str(png))
    assert code == 0, err
    assert "travel time" in out and "max tracking error" in out and "min braking margin" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_a_mission_with_an_unmapped_box_is_a_safety_stop(monkeypatch, capsys, plan_file: Path) -> None:
    _, _, ref = planned(str(MISSION))
    x, y, _, _ = ref.at(ref.length_m / 2)
    box = f"box={x - 0.05},{y - 0.05},{x + 0.05},{y + 0.05}"
    code, out, err = cli(monkeypatch, capsys, "run", str(plan_file), "--sim", "--quiet", "--sim-opts", box)
    assert code == 1
    assert err.count("\n") == 1 and "bump" in err and "s=" in err


def test_full_mode_warns(monkeypatch, capsys, plan_file: Path) -> None:
    code, _, err = cli(monkeypatch, capsys, "run", str(plan_file), "--sim", "--quiet", "--full")
    assert code == 0
    assert "Full mode" in err


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--sim", "--port", "/dev/null"], "exactly one of"),
        ([], "exactly one of"),
        (["--sim", "--sim-opts", "gain_left=abc"], "gain_left"),
        (["--sim", "--sim-opts", "nonsense=1"], "unknown parameter"),
        (["--sim", "--model", "create3"], "--model"),
        (["--sim", "--wheel-scale", "1.0"], "--wheel-scale"),
        (["--port", "/dev/null", "--realtime"], "--sim only"),
    ],
)
def test_bad_run_options_exit_2_with_one_line(
    monkeypatch, capsys, plan_file: Path, args: list[str], fragment: str
) -> None:
    code, _, err = cli(monkeypatch, capsys, "run", str(plan_file), *args)
    assert code == 2
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err


def test_missing_or_broken_inputs_exit_2(monkeypatch, capsys, tmp_path: Path) -> None:
    code, _, err = cli(monkeypatch, capsys, "run", str(tmp_path / "nope.yaml"), "--sim")
    assert code == 2 and "no such file" in err
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "create-vc/plan@1"')
    code, _, err = cli(monkeypatch, capsys, "run", str(bad), "--sim")
    assert code == 2 and "bad.json" in err and err.count("\n") == 1


def test_uncertified_plan_is_refused(monkeypatch, capsys, tmp_path: Path, plan_file: Path) -> None:
    data = json.loads(plan_file.read_text())
    data["certificate"]["ok"] = False
    path = tmp_path / "uncertified.json"
    path.write_text(json.dumps(data))
    code, _, err = cli(monkeypatch, capsys, "run", str(path), "--sim")
    assert code == 2 and ("certif" in err)


def test_port_that_does_not_exist_is_a_device_error(monkeypatch, capsys, plan_file: Path) -> None:
    code, _, err = cli(monkeypatch, capsys, "run", str(plan_file), "--port", "/dev/does-not-exist-cvc")
    assert code == 3 and err.count("\n") == 1


@pytest.mark.parametrize(
    "content",
    [
        None,
        "",
        "not json\n",
        '{"kind": "step"}\n',
        '{"kind": "header", "format": "other"}\n',
        '{"kind": "header", "format": "create-vc/run@1"}\n',
    ],
)
def test_report_bad_or_missing_log_exit_2(monkeypatch, capsys, tmp_path: Path, content: str | None) -> None:
    path = tmp_path / "run.jsonl"
    if content is not None:
        path.write_text(content)
    code, _, err = cli(monkeypatch, capsys, "report", str(path))
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err


def test_report_of_a_log_cut_short(monkeypatch, capsys, tmp_path: Path, plan_file: Path) -> None:
    log = tmp_path / "run.jsonl"
    code, _, _ = cli(monkeypatch, capsys, "run", str(plan_file), "--sim", "--quiet", "--log", str(log))
    assert code == 0
    lines = log.read_text().splitlines()
    cut = tmp_path / "cut.jsonl"
    cut.write_text("\n".join(lines[:300]) + "\n" + lines[300][:20])  # a crash mid-line
    code, out, err = cli(monkeypatch, capsys, "report", str(cut))
    assert code == 0, err
    assert "cut short" in out


@pytest.mark.slow
def test_ctrl_c_during_a_realtime_run_stops_with_exit_1(plan_file: Path, tmp_path: Path) -> None:
    import signal
    import subprocess
    import time

    log = tmp_path / "run.jsonl"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "create_vc",
            "run",
            str(plan_file),
            "--sim",
            "--realtime",
            "--quiet",
            "--log",
            str(log),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # wait until the loop runs (the log has step lines), then interrupt it like Ctrl-C does
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not log.exists() or log.read_text().count('"kind":"step"') < 80):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 1, err
    assert "interrupted" in err and err.count("\n") == 1
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    summary = next(line for line in lines if line["kind"] == "summary")
    assert summary["stop_code"] == "interrupted"


@pytest.mark.parametrize(
    ("fault", "code", "words"),
    [
        # A pulled cable is a device failure (exit 3): nothing can stop the robot any more, and it says so.
        ("disconnect_at=5", 3, ("lost the connection", "createsim://", "s=", "switch it off")),
        ("disconnect_at=0.01", 3, ("lost the connection", "before the first step", "switch it off")),
        # A stream that stops while the port still works is a safety stop (exit 1): the wheels are stopped.
        ("stop_stream_at=5", 1, ("lost sensor stream", "3 stream periods", "s=")),
    ],
)
def test_lost_connection_exits_3_and_lost_stream_exits_1_in_one_line(
    monkeypatch, capsys, fault: str, code: int, words: tuple[str, ...]
) -> None:
    got, _, err = cli(monkeypatch, capsys, "run", str(MISSION), "--sim", "--quiet", "--sim-opts", fault)
    assert got == code, err
    assert err.count("\n") == 1 and "Traceback" not in err
    for word in words:
        assert word in err
