"""Safe-mode reflexes and every fault switch of the simulated robot, through the byte interface."""

from __future__ import annotations

import math

import pytest
import serial
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.sim import Cliff, Simulator, TextLine, WheelDrop
from firmware_protocol import StreamParser
from tests.support.sim import ask, open_sim, read_for

FORWARD = bytes([137, 0, 200, 0x80, 0])
BACKWARD = bytes([137, 0xFF, 0x38, 0x80, 0])
SPIN = bytes([137, 0, 100, 0, 1])


def _mode(port) -> int:
    return ask(port, bytes([142, 35]), 1)[0]


def _assert_reflex_at(port, fault_time: float) -> None:
    """Ground truth: driving in Safe up to ``fault_time``, Passive from the first 15 ms tick at or after it,
    and the wheels slowing from there to a stop."""
    trace = port.sim.trace
    before = [t for t in trace if 0.3 <= t.time_s < fault_time]
    assert before and all(t.mode == 2 and abs(t.left_mps) > 0.1 for t in before)
    first_passive = next(t for t in trace if t.mode == 1 and t.time_s > 0.3)
    assert fault_time <= first_passive.time_s <= fault_time + 0.015 + 1e-9
    after = [t for t in trace if t.time_s >= first_passive.time_s]
    speeds = [abs(t.left_mps) for t in after]
    assert all(b <= a for a, b in zip(speeds, speeds[1:], strict=False))  # never speeds up again
    assert after[-1].left_mps == 0.0 and after[-1].right_mps == 0.0


# -- Safe reflexes -----------------------------------------------------------------------------


@pytest.mark.parametrize("model", ["create1", "create2"])
def test_safe_mode_cliff_while_driving_forward_stops_and_falls_to_passive(model: str) -> None:
    port = open_sim(model, cliff_at=1.0)
    port.write(bytes([128, 131]) + FORWARD)
    read_for(port, 2.0)
    assert _mode(port) == 1
    _assert_reflex_at(port, 1.0)
    assert ask(port, bytes([149, 4, 9, 10, 11, 12]), 4) == bytes([0, 1, 0, 0])  # default: front left
    assert port.sim.stats.reflexes == 1


def test_full_mode_ignores_the_cliff() -> None:
    port = open_sim("create2", cliff_at="1.0:right")
    port.write(bytes([128, 132]) + FORWARD)
    read_for(port, 2.0)
    assert _mode(port) == 3
    assert port.sim.truth.left_mps > 0.1
    assert ask(port, bytes([142, 12]), 1) == bytes([1])


def test_reversing_straight_off_a_cliff_is_allowed_but_spinning_is_not() -> None:
    port = open_sim("create1", cliff_at=0.5)
    port.write(bytes([128, 131]) + BACKWARD)
    read_for(port, 1.5)
    assert _mode(port) == 2 and port.sim.truth.left_mps < 0
    port.write(SPIN)
    read_for(port, 0.5)
    assert _mode(port) == 1


def test_safe_mode_wheel_drop_reflex_and_drop_bits() -> None:
    port = open_sim("create1", wheel_drop_at="1.0:caster")
    port.write(bytes([128, 131]) + FORWARD)
    read_for(port, 1.5)
    assert _mode(port) == 1
    _assert_reflex_at(port, 1.0)
    assert ask(port, bytes([142, 7]), 1) == bytes([0x10])
    c2 = open_sim("create2", wheel_drop_at="1.0:right")
    c2.write(bytes([128, 132]) + FORWARD)  # Full: no reflex, but no traction either
    read_for(c2, 1.0)
    x_at_drop = c2.sim.truth.x_m
    read_for(c2, 1.0)
    assert _mode(c2) == 3 and c2.sim.truth.x_m == pytest.approx(x_at_drop, abs=0.01)
    assert ask(c2, bytes([142, 7]), 1) == bytes([0x04])


def test_scheduled_events_turn_on_and_off() -> None:
    sim = Simulator("create2")
    sim.schedule(0.5, Cliff("left", True))
    sim.schedule(1.0, Cliff("left", False))
    sim.schedule(0.5, WheelDrop("left", True))
    sim.schedule(1.0, WheelDrop("left", False))
    sim.receive(bytes([128]))
    sim.clock.sleep(0.7)
    sim.take_output()
    sim.receive(bytes([149, 2, 7, 9]))
    sim.clock.sleep(0.01)
    assert sim.take_output() == bytes([0x08, 1])
    sim.clock.sleep(0.5)
    sim.receive(bytes([149, 2, 7, 9]))
    sim.clock.sleep(0.01)
    assert sim.take_output() == bytes([0, 0])


# -- byte faults -------------------------------------------------------------------------------


def _stream_for(port, seconds: float):
    parser = StreamParser(port.sim.model, expected_ids=[100])
    port.write(bytes([128, 148, 1, 100]))
    frames = parser.feed(read_for(port, seconds))
    return frames, parser.stats


def test_dropped_bytes_break_frames_and_the_parser_resyncs() -> None:
    frames, stats = _stream_for(open_sim("create2", drop_rate=0.002, seed=3), 3.0)
    assert 100 < len(frames) < 199
    assert stats.rejected + stats.truncated > 0


def test_corrupted_bytes_fail_checksums() -> None:
    port = open_sim("create2", corrupt_rate=0.002, seed=3)
    frames, stats = _stream_for(port, 3.0)
    assert stats.bad_checksums + stats.bad_lengths + stats.unknown_ids > 0
    assert 100 < len(frames) < 199
    assert port.sim.out_faults.corrupted > 0


def test_byte_faults_are_deterministic_per_seed() -> None:
    def stream(seed: int):
        port = open_sim("create2", corrupt_rate=0.01, drop_rate=0.01, seed=seed)
        port.write(bytes([128, 148, 1, 100]))
        return read_for(port, 1.0), port.sim.out_faults

    a, faults_a = stream(5)
    b, faults_b = stream(5)
    clean = open_sim("create2")
    clean.write(bytes([128, 148, 1, 100]))
    # Faults did fire (about 1% of ~5,500 bytes each way), the same ones for the same seed...
    assert faults_a.corrupted > 10 and faults_a.dropped > 10
    assert (faults_b.corrupted, faults_b.dropped) == (faults_a.corrupted, faults_a.dropped)
    assert b == a
    assert a != read_for(clean, 1.0)
    # ...and other ones for another seed.
    c, faults_c = stream(6)
    assert c != a


def test_host_to_robot_drops() -> None:
    port = open_sim("create2", in_drop_rate=1.0)
    port.write(bytes([128]))
    assert read_for(port, 0.1) == b"" and port.sim.mode == 0


def test_text_lines_in_the_output_between_frames() -> None:
    port = open_sim("create2", text_every=0.5, text_at=0.25)
    parser = StreamParser("create2", expected_ids=[100])
    port.write(bytes([128, 148, 1, 100]))
    raw = read_for(port, 2.0)
    assert raw.count(b"bat: ") == 4  # at 0.25 (text_at), 0.5, 1.0, 1.5; the 2.0 one is still on the wire
    frames = parser.feed(raw)
    assert len(frames) >= 130 and parser.stats.bytes_skipped > 100  # the text is skipped, frames survive
    sim = Simulator("create1")
    sim.schedule(0.1, TextLine("hello\r\n"))
    sim.clock.sleep(0.2)
    assert sim.take_output() == b"hello\r\n"


def test_stop_stream_at_time_and_resume() -> None:
    port = open_sim("create2", stop_stream_at=1.0)
    port.write(bytes([128, 148, 1, 35]))
    assert len(read_for(port, 1.01)) > 300
    assert read_for(port, 1.0) == b""
    port.write(bytes([150, 1]))
    assert len(read_for(port, 0.5)) > 100


def test_disconnect_at_time_fails_reads_and_writes() -> None:
    port = open_sim("create2", disconnect_at=1.0, timeout=5.0)
    port.write(bytes([128, 148, 1, 35]))
    with pytest.raises(serial.SerialException, match="disconnected"):
        port.read(100_000)
    assert port.clock.now() == pytest.approx(1.0, abs=0.02)
    with pytest.raises(serial.SerialException):
        port.write(bytes([128]))


# Any byte but the Create 1 waits (a wait for a distance or an event can last forever, as on the robot).
_NOT_WAITS = st.integers(0, 255).filter(lambda b: not 155 <= b <= 158)


@settings(max_examples=40, deadline=None)
@given(st.lists(_NOT_WAITS, max_size=300).map(bytes), st.sampled_from(["create1", "create2"]))
def test_arbitrary_host_bytes_never_break_the_firmware(data: bytes, model: str) -> None:
    sim = Simulator(model)
    sim.receive(bytes([128]) + data)
    sim.clock.sleep(0.5)
    sim.take_output()
    assert sim.stats.bytes_in >= 1 and sim.time_s == pytest.approx(0.5)
    # Whatever the garbage did, the command stream realigns: a pending variable-length command
    # swallows at most 512 bytes (a Song of 255 notes), every later 128 is a Start.
    sim.clock.sleep(0.2)  # past the 100 ms a Baud command deafens the robot
    before = sim.stats.commands
    sim.receive(bytes([128]) * 1024)
    sim.clock.sleep(0.5)
    assert sim.stats.commands - before >= 1024 - 512
    assert sim.mode in (1, 2, 3)  # Started (a looping script may have moved it on to Safe or Full)


def test_old_create2_firmware_angle_scale() -> None:
    port = open_sim("create2", angle_scale=0.324056, steps=0)
    port.write(bytes([128, 131, 137, 0, 100, 0, 1]))  # spin CCW
    ask(port, bytes([142, 20]), 2)
    read_for(port, 2.0)
    turned = math.degrees(port.sim.truth.heading_rad)
    reported = int.from_bytes(ask(port, bytes([142, 20]), 2), "big", signed=True)
    assert reported == pytest.approx(turned * 0.324056, abs=1.0)


def test_host_to_robot_corruption_garbles_commands() -> None:
    clean = open_sim("create2", seed=2)
    noisy = open_sim("create2", seed=2, in_corrupt_rate=0.5)
    for port in (clean, noisy):
        port.write(bytes([128, 142, 35]) * 20)
    assert read_for(clean, 0.2) == bytes([1]) * 20
    assert read_for(noisy, 0.2) != bytes([1]) * 20
    assert noisy.sim.in_faults.corrupted > 0
