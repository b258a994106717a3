"""The handshake: a robot still coming up, bytes lost after mode changes, a stale stream, the RTT log."""

from __future__ import annotations

import logging

import pytest

from create_vc.driver import Create, Mode
from firmware_protocol import commands
from tests.support.sim import open_sim, read_for


def test_a_robot_still_booting_is_waited_for() -> None:
    port = open_sim("create2", boot=1.5)
    with Create(port) as robot:
        assert robot.mode() is Mode.PASSIVE
    assert port.sim.stats.ignored_deaf > 0  # the first attempts really went unheard


def test_the_simulated_robot_loses_bytes_sent_right_after_a_mode_command() -> None:
    port = open_sim("create2", mode_deaf=0.02)
    port.write(commands.start() + commands.query_list("create2", [35]))
    assert read_for(port, 0.1) == b""
    port.clock.sleep(0.02)
    port.write(commands.query_list("create2", [35]))
    assert read_for(port, 0.05) == b"\x01"


@pytest.mark.parametrize("model", ["create1", "create2"])
def test_the_driver_pauses_after_mode_commands(model: str) -> None:
    port = open_sim(model, mode_deaf=0.02)
    with Create(port, model=model) as robot:
        robot.safe()
        robot.full()
        robot.passive()
        assert robot.mode() is Mode.PASSIVE


def test_a_stream_left_running_by_an_earlier_session_is_flushed() -> None:
    port = open_sim("create2")
    port.write(commands.start() + commands.stream("create2", [100]))
    port.clock.sleep(1.0)
    port.close()
    port.open()
    with Create(port) as robot:
        assert robot.query([35]) == {35: 1}


def test_the_round_trip_is_measured_and_logged(caplog: pytest.LogCaptureFixture) -> None:
    port = open_sim("create2", latency=0.01)
    with caplog.at_level(logging.INFO, logger="create_vc.driver"):
        with Create(port) as robot:
            rtt = robot.link_latency_s
    # 10 ms command latency plus 3 + 1 bytes at 115200.
    assert rtt is not None and 0.010 < rtt < 0.012
    assert any("round trip" in record.getMessage() for record in caplog.records)
