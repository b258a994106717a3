"""The driver over a real pseudo-terminal served by `create-vc sim` (realtime clock, wall time)."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
from collections.abc import Iterator

import pytest

from create_vc.driver import Create
from create_vc.errors import DeviceError
from firmware_protocol.models import Mode


@pytest.fixture
def pty_sim() -> Iterator[str]:
    """Start `create-vc sim` and yield its device path; SIGINT it afterwards."""
    server = subprocess.Popen(
        [sys.executable, "-m", "create_vc", "sim", "--model", "create2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert server.stdout is not None
        path = server.stdout.readline().strip()
        assert path.startswith("/dev/"), f"unexpected first line {path!r}"
        assert os.path.exists(path)
        yield path
    finally:
        server.send_signal(signal.SIGINT)
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()


def test_connect_query_stream_and_close_over_a_pty(pty_sim: str) -> None:
    with Create(pty_sim) as robot:
        assert robot.port_name == pty_sim
        assert robot.mode() is Mode.PASSIVE
        values = robot.query([35, 22, 43, 44])
        assert values[35] == 1 and values[22] > 10000
        robot.safe()
        robot.start_stream()
        frames = [robot.read_frame() for _ in range(20)]
        assert all(frame.mode is Mode.SAFE for frame in frames)
        robot.drive(0.2, math.inf)
        for _ in range(30):
            robot.read_frame()
        assert robot.query([35]) == {35: 2}  # a one-shot read while streaming
        for _ in range(10):
            robot.read_frame()
        assert robot.pose.x_m > 0.05
    assert robot.closed
    # A second session on the same device finds the robot stopped in Passive.
    with Create(pty_sim) as again:
        assert again.mode() is Mode.PASSIVE
        assert again.query([41, 42]) == {41: 0, 42: 0}


def test_a_pty_with_nobody_behind_it_gives_no_answer() -> None:
    import pty

    master, slave = pty.openpty()
    try:
        with pytest.raises(DeviceError, match="no answer"):
            with Create(os.ttyname(slave), timeout_s=0.05):
                pass
    finally:
        os.close(master)
        os.close(slave)
