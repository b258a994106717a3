"""End to end over a real pseudo-terminal: the server in a thread, and `create-vc sim` as a process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading

import pytest
import serial

from create_vc.sim import RealtimeClock, SimConfig, Simulator
from create_vc.sim.pty_server import PtyServer
from firmware_protocol import StreamParser


def _talk(path: str, baud: int) -> tuple[bytes, int, int]:
    """Open the device, Start + Safe, ask the mode, read 10 stream frames; close.

    Returns (mode reply, valid frames, rejected candidates). Generous timeouts, no timing asserted.
    """
    with serial.Serial(path, baud, timeout=5.0) as port:
        port.write(bytes([128, 131, 142, 35]))
        mode = port.read(1)
        port.write(bytes([148, 1, 7]))
        parser = StreamParser("create2", expected_ids=[7])
        frames = 0
        for _ in range(200):
            frames += len(parser.feed(port.read(port.in_waiting or 1)))
            if frames >= 10:
                break
        port.write(bytes([148, 0, 128]))
        port.flush()
    return mode, frames, parser.stats.rejected


@pytest.fixture
def server():
    sim = Simulator("create2", config=SimConfig(clock="realtime"), clock=RealtimeClock())
    srv = PtyServer(sim)
    stop = threading.Event()
    thread = threading.Thread(target=srv.serve, args=(stop.is_set,), daemon=True)
    thread.start()
    yield srv
    stop.set()
    thread.join(timeout=2.0)
    srv.close()


def test_open_talk_close_reopen_over_a_pty(server: PtyServer) -> None:
    for _ in range(3):
        mode, frames, rejected = _talk(server.path, 115200)
        assert mode == bytes([2])
        assert frames >= 10 and rejected == 0
    assert server.sim.stats.frames >= 30
    assert server.bytes_from_host > 0 and server.bytes_to_host > 0


def test_the_pty_is_raw_no_echo_no_newline_translation(server: PtyServer) -> None:
    with serial.Serial(server.path, 115200, timeout=0.3) as port:
        port.write(bytes([10, 13, 3, 26, 128]))  # ^C/^Z are no signals; Off ignores the first four
        # Query List with n = 13 (CR): a CR->NL translation would make it n = 10 and a shorter reply.
        port.write(bytes([149, 13] + [35] * 13))
        assert port.read(20) == bytes([1] * 13)  # nothing echoed back either
        # The cliff signal 2600 is 0x0A 0x28: an NL->CR NL translation would add a byte.
        port.write(bytes([142, 28]))
        assert port.read(3) == bytes([0x0A, 0x28])
    assert server.sim.stats.ignored_off == 4 and server.sim.stats.unknown_opcodes == 0


def test_create_vc_sim_command_serves_prints_path_and_summary() -> None:
    exe = os.path.join(os.path.dirname(sys.executable), "create-vc")
    proc = subprocess.Popen(
        [exe, "sim", "--model", "create1", "--set", "slip=0.0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        path = proc.stdout.readline().rstrip("\n")
        assert path.startswith("/dev/") and " " not in path
        for _ in range(2):
            with serial.Serial(path, 57600, timeout=1.0) as port:
                port.write(bytes([128, 142, 35]))
                assert port.read(1) == bytes([1])
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sim: create1 bytes_in=6 ")
    assert "commands=4" in lines[0] and "unknown_opcodes=0" in lines[0] and "pose=(" in lines[0]


def test_create_vc_sim_rejects_a_bad_setting_in_one_line() -> None:
    exe = os.path.join(os.path.dirname(sys.executable), "create-vc")
    proc = subprocess.run([exe, "sim", "--set", "slip=lots"], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "slip" in proc.stderr and "Traceback" not in proc.stderr


def test_pty_server_stops_serving_when_the_cable_is_pulled() -> None:
    sim = Simulator("create2", config=SimConfig(clock="realtime", disconnect_at_s=0.2), clock=RealtimeClock())
    srv = PtyServer(sim)
    thread = threading.Thread(target=srv.serve, args=(lambda: False,), daemon=True)
    thread.start()
    thread.join(timeout=3.0)
    assert not thread.is_alive() and sim.disconnected
    srv.close()
