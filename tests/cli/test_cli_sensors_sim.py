"""`create-vc sensors` against the simulator, and its one-line errors and exit codes."""

from __future__ import annotations

import os
import pty
import select
import signal
import subprocess
import sys
import time

import pytest
from typer.testing import CliRunner

from create_vc.cli import app

runner = CliRunner()


def run_cli(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "COLUMNS": "160"}
    return subprocess.run(
        [sys.executable, "-m", "create_vc", *args], capture_output=True, text=True, timeout=timeout, env=env
    )


@pytest.mark.parametrize(
    ("model", "expected"),
    [
        ("create1", ["cargo bay analog", "distance", "0 mm", "Passive", "mV", "none"]),
        ("create2", ["left encoder", "counts", "light bumper", "Passive", "mAh"]),
    ],
)
def test_one_shot_table_names_every_sensor_with_units(model: str, expected: list[str]) -> None:
    result = runner.invoke(app, ["sensors", "--sim", "--model", model], env={"COLUMNS": "160"})
    assert result.exit_code == 0, result.output
    for text in expected:
        assert text in result.output
    last_id = 42 if model == "create1" else 58
    rows = [line for line in result.output.splitlines() if line.strip().startswith(("│", "┃"))]
    ids = {int(cell) for line in rows for cell in [line.strip("│┃ ").split("│")[0].strip()] if cell.isdigit()}
    assert ids == set(range(7, last_id + 1))


def test_watch_streams_until_stopped() -> None:
    result = runner.invoke(app, ["sensors", "--sim", "--watch", "--max-frames", "20"], env={"COLUMNS": "160"})
    assert result.exit_code == 0, result.output
    assert "frames" in result.output and "OI mode" in result.output


def _read_until(fd: int, marker: bytes, deadline_s: float, times: int = 1) -> bytes:
    """Read a pty until ``marker`` has shown up ``times`` times (or the writer closed it); fails at the
    deadline."""
    data = b""
    end = time.monotonic() + deadline_s
    while data.count(marker) < times:
        remaining = end - time.monotonic()
        assert remaining > 0, f"no {marker!r} within {deadline_s} s; got {data[-300:]!r}"
        if select.select([fd], [], [], min(remaining, 0.2))[0]:
            try:
                chunk = os.read(fd, 65536)
            except OSError:  # the writer closed the pty (Linux reports EIO)
                break
            if not chunk:
                break
            data += chunk
    return data


def test_watch_ends_cleanly_on_ctrl_c() -> None:
    # On a terminal the live table is drawn as it goes (on a pipe rich draws only the last frame), so
    # stdout is a pty and Ctrl-C comes once the table has been drawn from the stream, not after a fixed
    # sleep. It waits for the second drawing, the first live refresh: the first is drawn as the live
    # display starts, an instant before the watch loop that turns Ctrl-C into a normal end is entered.
    env = {**os.environ, "COLUMNS": "160"}
    master, slave = pty.openpty()
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "create_vc", "sensors", "--sim", "--watch"],
            stdout=slave,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        os.close(slave)
        _read_until(master, b"bumps and wheel drops", deadline_s=60, times=2)
        proc.send_signal(signal.SIGINT)
        out = _read_until(master, b"\0never", deadline_s=30).decode("utf-8", "replace")  # until it exits
        err = proc.stderr.read() if proc.stderr else ""
        assert proc.wait(timeout=20) == 0, err
    finally:
        os.close(master)
    assert "Traceback" not in err and "OI mode" in out


def test_missing_device_is_one_line_exit_3() -> None:
    result = run_cli("sensors", "--port", "/dev/no-such-robot")
    assert result.returncode == 3
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "/dev/no-such-robot" in lines[0] and "Traceback" not in result.stderr


def test_silent_device_is_one_line_exit_3() -> None:
    master, slave = pty.openpty()
    try:
        result = run_cli("sensors", "--port", os.ttyname(slave), "--model", "create1")
    finally:
        os.close(master)
        os.close(slave)
    assert result.returncode == 3
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "no answer" in lines[0] and "19200" in lines[0]


@pytest.mark.parametrize(
    "args",
    [
        ("sensors",),
        ("sensors", "--sim", "--port", "/dev/ttyUSB0"),
        ("sensors", "--sim", "--model", "create3"),
    ],
)
def test_bad_usage_is_one_line_exit_2(args: tuple[str, ...]) -> None:
    result = run_cli(*args)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
