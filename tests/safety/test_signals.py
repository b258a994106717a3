"""SIGTERM, SIGHUP and SIGQUIT stop a real `create-vc` process like Ctrl-C: wheels stopped, one line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.executive.test_executive_simruns import mission_paths, planned

MISSION = mission_paths()[-2]  # the embedded two-box room (Create 2)


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    _, plan, _ = planned(str(MISSION))
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    path.write_text(json.dumps(plan))
    return path


def _wait_for(predicate, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.02)
    raise AssertionError("timed out waiting")


def _moving_steps(log: Path) -> int:
    """Step lines with a forward command of at least 50 mm/s (the robot is really driving)."""
    if not log.exists():
        return 0
    count = 0
    for line in log.read_text().splitlines():
        if '"kind":"step"' not in line:
            continue
        try:
            cmd = json.loads(line)["cmd"]
        except (ValueError, KeyError):
            continue  # a line being written
        speed = cmd.get("v_mm_s", (cmd.get("left_mm_s", 0) + cmd.get("right_mm_s", 0)) / 2)
        count += abs(speed) >= 50
    return count


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT])
def test_a_stop_signal_during_a_realtime_run_stops_the_wheels(plan_file: Path, tmp_path: Path, sig) -> None:
    log = tmp_path / "run.jsonl"
    proc = subprocess.Popen(
        [sys.executable, "-m", "create_vc", "run", str(plan_file), "--sim", "--realtime", "--quiet"]
        + ["--log", str(log)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait_for(lambda: _moving_steps(log) >= 20)
        proc.send_signal(sig)
        time.sleep(0.01)
        proc.send_signal(sig)  # a second signal during the stop must not cut it short
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert f"interrupted ({sig.name})" in err
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    summary = next(line for line in lines if line["kind"] == "summary")
    assert summary["stop_code"] == "interrupted" and summary["exit_code"] == 1
    steps = [line for line in lines if line["kind"] == "step"]
    last_step_t = steps[-1]["t"]
    truth = next(line for line in lines if line["kind"] == "truth")
    # Ground truth (simulator ticks): the wheels were turning before the signal and are at rest at the end.
    trace = truth["trace"]
    assert max(abs(row[4]) for row in trace) > 0.05
    # The stop: commanded at once, then seen obeyed (packets 39-42 all 0 in a checksummed frame) within
    # 0.1 s of the last step, and the summary is the log's last line.
    events = [line for line in lines if line["kind"] == "event"]
    assert any(e["event"] == "stop_command" for e in events)
    assert any(e["event"] == "stop" and e["code"] == "interrupted" for e in events)
    assert lines[-1]["kind"] == "summary"
    stop = lines[-1]["stop"]
    assert stop["confirmed"] is True and stop["confirmed_at"] - last_step_t <= 0.1


@pytest.mark.parametrize("delay_s", [0.15, 0.4, 0.7, 1.2])
def test_an_early_signal_in_sensors_watch_ends_cleanly(delay_s: float) -> None:
    """The early-signal race: a signal while the program starts (imports, connect, first frame) ends the
    watch like Ctrl-C does later: exit 0, no traceback, no hang. (Fixed delays are the point here: they
    land in the different start-up phases; the output goes to a pipe, so there is nothing to wait for.)

    A signal that lands before the interpreter reaches the program's first line (create_vc/__init__
    installs the handlers first thing) ends it by the signal's default action, before anything was
    opened or printed: that is allowed only for the earliest delay, on a loaded machine, and only silent.
    """
    env = {**os.environ, "COLUMNS": "160"}
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        proc = subprocess.Popen(
            [sys.executable, "-m", "create_vc", "sensors", "--sim", "--watch"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        time.sleep(delay_s)
        proc.send_signal(sig)
        try:
            out, err = proc.communicate(timeout=20)
        finally:
            if proc.poll() is None:
                proc.kill()
        if proc.returncode == -sig and delay_s < 0.3:  # before the interpreter ran a line of ours
            assert out == "" and err == "", (sig, out, err)
            continue
        assert proc.returncode == 0, (sig, delay_s, err)
        assert "Traceback" not in err and err.count("\n") <= 1, err


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_during_a_run_over_a_pty_stops_the_wheels(plan_file: Path, tmp_path: Path, sig) -> None:
    """`create-vc sim` on a pseudo-terminal, `create-vc run --port` on it: after the signal the encoders
    (read straight from the pty, no driver) no longer move, and the stop was confirmed within 0.1 s."""
    import serial
    import yaml

    mission = tmp_path / "mission.yaml"
    mission.write_text(yaml.safe_dump(json.loads(plan_file.read_text())["mission"]))
    server = subprocess.Popen(
        [sys.executable, "-m", "create_vc", "sim", "--mission", str(mission)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    log = tmp_path / "run.jsonl"
    try:
        assert server.stdout is not None
        device = server.stdout.readline().strip()
        assert device.startswith("/dev/"), device
        proc = subprocess.Popen(
            [sys.executable, "-m", "create_vc", "run", str(plan_file), "--port", device, "--quiet"]
            + ["--log", str(log)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            _wait_for(lambda: _moving_steps(log) >= 20)
            proc.send_signal(sig)
            _, err = proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == 1, err
        # one error line; a real port without --robot also has the one "uncalibrated" warning (issue 15)
        errors = [line for line in err.splitlines() if "warning: the robot is uncalibrated" not in line]
        assert len(errors) == 1 and f"interrupted ({sig.name})" in err
        lines = [json.loads(line) for line in log.read_text().splitlines()]
        last_step_t = [line for line in lines if line["kind"] == "step"][-1]["t"]
        stop = lines[-1]["stop"]
        assert lines[-1]["kind"] == "summary" and stop["confirmed"] is True
        assert stop["confirmed_at"] - last_step_t <= 0.1
        # Ground truth from the robot itself: encoders 43/44 read twice, 0.3 s apart, do not change.
        with serial.Serial(device, 115200, timeout=0.5) as port:
            readings = []
            for _ in range(2):
                port.reset_input_buffer()
                port.write(bytes([149, 2, 43, 44]))
                readings.append(port.read(4))
                time.sleep(0.3)
        assert len(readings[0]) == 4 and readings[0] == readings[1], readings
    finally:
        server.send_signal(signal.SIGINT)
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()
