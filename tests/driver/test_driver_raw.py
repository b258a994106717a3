"""The driver's raw-bytes API for Create 1 scripts: send_raw, read_exact and detach (no stop on close)."""

from __future__ import annotations

from typing import Any

import pytest
import serial

import create_vc  # noqa: F401  (registers the createsim:// handler)
from create_vc.driver import Create
from create_vc.errors import DeviceError
from firmware_protocol import commands


def _port(**params: object) -> Any:
    query = "&".join(f"{k}={v}" for k, v in {"model": "create1", **params}.items())
    return serial.serial_for_url(f"createsim://?{query}", baudrate=57600, timeout=0.1)


def _record_writes(port: Any) -> list[bytes]:
    log: list[bytes] = []
    original = port.write

    def write(data: bytes) -> int | None:
        log.append(bytes(data))
        return original(data)

    port.write = write
    return log


# Safe; Drive 100 mm/s straight; Wait Distance 2000 mm; Drive 0.
SCRIPT = bytes([131, 137, 0, 100, 128, 0, 156, 7, 208, 137, 0, 0, 128, 0])


def test_send_raw_writes_bytes_as_is_and_read_exact_reads_the_reply() -> None:
    port = _port()
    log = _record_writes(port)
    robot = Create(port, model="create1")
    try:
        robot.connect()
        before = len(log)
        robot.send_raw(commands.script(SCRIPT))
        assert log[before:] == [bytes([152, len(SCRIPT)]) + SCRIPT]
        assert robot.last_command is None  # raw bytes bypass the driver's motion bookkeeping
        robot.send_raw(commands.show_script(), flush_input=True)
        assert robot.read_exact(1 + len(SCRIPT), 0.5) == bytes([len(SCRIPT)]) + SCRIPT
        # Nothing more to read: a short (here empty) result once the time is up, not an exception.
        t0 = robot.clock.now()
        assert robot.read_exact(3, 0.2) == b""
        assert robot.clock.now() - t0 == pytest.approx(0.2, abs=0.02)
        with pytest.raises(ValueError):
            robot.read_exact(1, 0.0)
    finally:
        robot.close()


def test_raw_io_is_refused_while_streaming_and_after_close() -> None:
    robot = Create(_port(), model="create1")
    robot.connect()
    robot.start_stream()
    with pytest.raises(RuntimeError, match="stop_stream"):
        robot.send_raw(commands.show_script())
    with pytest.raises(RuntimeError, match="stop_stream"):
        robot.read_exact(1)
    robot.close()
    with pytest.raises(DeviceError, match="closed"):
        robot.send_raw(b"\x80")


def test_close_after_detach_sends_nothing_and_leaves_the_script_playing() -> None:
    port = _port()
    sim = port.sim
    log = _record_writes(port)
    robot = Create(port, model="create1")
    robot.connect()
    robot.send_raw(commands.script(SCRIPT))
    robot.send_raw(commands.play_script())
    robot.detach()
    assert robot.detached
    sent = len(log)
    robot.close()
    assert len(log) == sent  # no Drive Direct 0, Pause Stream or Start went out
    assert not port.is_open
    port.clock.sleep(2.0)
    assert sim.stats.bytes_in == sum(len(b) for b in log)  # the robot received nothing more either
    assert sim.truth.left_mps == pytest.approx(0.1) and sim.mode == 2  # still driving its script, in Safe


def test_close_without_detach_sends_the_stop_sequence() -> None:
    port = _port()
    log = _record_writes(port)
    robot = Create(port, model="create1")
    robot.connect()
    robot.send_raw(commands.script(SCRIPT))
    sent = len(log)
    robot.close()
    assert log[sent:] == [bytes([145, 0, 0, 0, 0]), bytes([150, 0]), bytes([128])]
