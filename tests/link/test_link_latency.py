"""USB receive batching: low-latency mode, the warning, the round trip, and streams that survive it."""

from __future__ import annotations

import pytest

from create_vc.driver import Create
from firmware_protocol import commands
from tests.support.sim import open_sim


def test_batching_holds_a_reply_until_the_adapter_timer_expires() -> None:
    port = open_sim("create2", rx_batch=0.016, timeout=0.0)
    port.write(commands.start())
    port.clock.sleep(0.05)
    sent = port.clock.now()
    port.write(commands.query_list("create2", [35]))
    # On the line the reply is complete ~0.4 ms later; the host sees it only after 16 ms.
    port.clock.sleep(0.015)
    assert port.read(1) == b""
    port.clock.sleep(0.0015)
    assert port.read(1) == b"\x01"
    assert 0.016 <= port.clock.now() - sent < 0.018


def test_a_full_usb_packet_is_released_before_the_timer() -> None:
    port = open_sim("create2", rx_batch=0.016, timeout=0.0)
    port.write(commands.start())
    port.clock.sleep(0.05)
    port.write(commands.sensors("create2", 100))  # 80 bytes: 6.9 ms at 115200
    port.clock.sleep(0.0065)  # 62 bytes are on the line after 5.4 ms
    assert len(port.read(200)) == 62


def test_low_latency_mode_cuts_the_round_trip() -> None:
    port = open_sim("create2", rx_batch=0.016)
    with Create(port) as robot:
        assert port.latency_timer_ms == 1
        assert robot.link_latency_s is not None and robot.link_latency_s < 0.003


def test_where_low_latency_is_refused_a_warning_names_the_sysfs_fix_and_the_rtt_shows_it() -> None:
    port = open_sim("create2", rx_batch=0.016, low_latency="refuse")
    warnings: list[str] = []
    with Create(port, warn=warnings.append) as robot:
        assert robot.link_latency_s is not None and robot.link_latency_s >= 0.016
    assert len(warnings) == 1 and "latency_timer" in warnings[0] and "16 ms" in warnings[0]


def _drive_and_count(model: str, **params: object) -> tuple[int, int, int]:
    """Frames read in 20 s of an arc in Safe, and (Create 1) the counter reads used / rejected."""
    port = open_sim(model, **params)
    with Create(port, model=model) as robot:
        robot.safe()
        robot.start_stream()
        robot.drive(0.2, 1.0)
        frames = 0
        while robot.clock.now() < 20.0:
            robot.read_frame()  # StreamStalled would fail the test
            frames += 1
        robot.stop()
        return frames, robot.odometry_reads, robot.odometry_reads_rejected


@pytest.mark.parametrize("model", ["create1", "create2"])
def test_a_stream_under_16_ms_batching_never_stalls(model: str) -> None:
    batched = _drive_and_count(model, rx_batch=0.016, low_latency="refuse")
    prompt = _drive_and_count(model)
    # Batching delays bytes but loses none: nearly the frames of a prompt link. Create 1 pauses the
    # stream for a counter read every 0.5 s, and each pause waits about one batch (16 ms) longer for
    # its reply: ~3 frames of 33 per second, so 90 % rather than all.
    assert batched[0] >= 0.9 * prompt[0]
    if model == "create1":
        assert batched[1] > 0 and batched[2] == 0  # the counter reads were all taken, none rejected
