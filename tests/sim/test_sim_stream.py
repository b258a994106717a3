"""Stream (148) frames from the simulated robot: period, exact format, pause/resume, baud budget."""

from __future__ import annotations

import pytest

from firmware_protocol import StreamParser, commands, frame_size
from tests.support.sim import open_sim, read_for

LIBCREATE_C1 = [7, 8, 9, 10, 11, 12, 13, 14, 15, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 35]
LIBCREATE_C2 = [7, 8, 9, 10, 11, 12, 13, 14, 15, 17, 18, 21, 22, 23, 24, 25, 26, 35,
                43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 58]  # fmt: skip


@pytest.mark.parametrize(
    ("model", "ids", "size"), [("create1", LIBCREATE_C1, 49), ("create2", LIBCREATE_C2, 75)]
)
def test_frames_come_every_15_ms_in_the_spec_format(model: str, ids: list[int], size: int) -> None:
    port = open_sim(model, timeout=1.0)
    port.write(bytes([128, 131]) + commands.stream(model, ids))
    assert frame_size(model, ids) == size
    parser = StreamParser(model, expected_ids=ids)
    arrivals = []
    for _ in range(100):
        raw = port.read(size)
        arrivals.append(port.clock.now())
        assert raw[0] == 19 and raw[1] == size - 3 and sum(raw) % 256 == 0
        assert list(raw[2:3]) == [ids[0]]
        frames = parser.feed(raw)
        assert len(frames) == 1 and frames[0].ids == tuple(ids)
    periods = [b - a for a, b in zip(arrivals, arrivals[1:], strict=False)]
    assert min(periods) == pytest.approx(0.015, abs=1e-9) and max(periods) == pytest.approx(0.015, abs=1e-9)
    # The last byte of a frame lands size × 10 bits after the tick that sent it.
    baud = port.sim.firmware.baud
    offset = (arrivals[0] + 1e-12) % 0.015
    assert offset == pytest.approx(size * 10 / baud, abs=1e-9)
    assert parser.stats.rejected == 0 and parser.stats.bytes_skipped == 0


def test_golden_frame_bytes_create2_encoders() -> None:
    # docs/oi_notes.md §4 worked example 1 shape: 148 2 43 44 -> 19 6 43 hi lo 44 hi lo checksum.
    port = open_sim("create2", timeout=1.0)
    port.write(bytes([128, 131, 148, 2, 43, 44]))
    frame = port.read(9)
    assert frame == bytes([19, 6, 43, 0, 0, 44, 0, 0, 144])  # 19+6+43+44 = 112; 112 + 144 = 256


def test_group_100_stream_and_its_decoded_values() -> None:
    port = open_sim("create2", timeout=1.0)
    port.write(bytes([128, 132, 148, 1, 100]))
    raw = port.read(84)
    assert raw[:3] == bytes([19, 81, 100]) and len(raw) == 84
    frame = StreamParser("create2", expected_ids=[100]).feed(raw)[0]
    assert sorted(frame.values) == list(range(7, 59))
    assert frame.values[35] == 3 and frame.values[38] == 1


def test_stream_pause_resume_and_148_0() -> None:
    port = open_sim("create2", timeout=0.1)
    port.write(bytes([128, 148, 1, 35]))
    frame = bytes([19, 2, 35, 1, (-(19 + 2 + 35 + 1)) & 0xFF])
    read_for(port, 0.02)
    assert read_for(port, 0.15) == frame * 10
    port.write(bytes([150, 0]))
    read_for(port, 0.02)
    assert read_for(port, 0.3) == b""
    port.write(bytes([150, 1]))
    read_for(port, 0.02)
    assert read_for(port, 0.15) == frame * 10
    port.write(bytes([148, 0]))
    read_for(port, 0.02)
    assert read_for(port, 0.3) == b""
    port.write(bytes([150, 1]))  # nothing to resume: the list was cleared
    assert read_for(port, 0.3) == b""
    assert port.sim.firmware.vals[38] == 0


def test_a_sensors_reply_during_a_stream_goes_out_after_the_frame_on_the_line() -> None:
    port = open_sim("create2", timeout=1.0)
    port.write(bytes([128, 131, 148, 1, 7]))  # 5-byte frames
    port.read(5)
    head = port.read(1)  # the next frame has started
    assert head == bytes([19])
    port.write(bytes([142, 35]))
    assert port.read(4) == bytes([2, 7, 0, (-(19 + 2 + 7)) & 0xFF])  # the rest of that frame, intact
    assert port.read(1) == bytes([2])  # then the reply
    assert port.read(5)[:3] == bytes([19, 2, 7])  # then frames again


def test_a_stream_that_outgrows_the_baud_comes_late_then_corrupt() -> None:
    # Group 6 twice at 57600: 109-byte frames, but only 86 bytes fit in 15 ms.
    port = open_sim("create1", timeout=1.0)
    ids = [6, 6]
    assert frame_size("create1", ids) == 109
    port.write(bytes([128, 148, 2, 6, 6]))
    parser = StreamParser("create1", expected_ids=ids)
    early = parser.feed(read_for(port, 0.15))
    assert early and parser.stats.rejected == 0  # the transmit buffer absorbs the backlog: valid ...
    assert len(early) <= 7  # ... but late: 10 ticks sent 10 frames, at most 7 made it through
    late = parser.feed(read_for(port, 3.0))
    assert parser.stats.rejected + parser.stats.truncated > 20  # then the transmit buffer overflows
    assert len(late) < 3.0 / 0.015 / 2
    # The same stream at a rate it fits is clean.
    ok = open_sim("create2", timeout=1.0)
    ok.write(bytes([128, 148, 2, 6, 6]))
    clean = StreamParser("create2", expected_ids=ids)
    assert len(clean.feed(read_for(ok, 3.0))) >= 199 and clean.stats.rejected == 0  # the 200th is on the wire


def test_stream_requests_with_unknown_ids_or_n_over_255_are_ignored() -> None:
    port = open_sim("create1", timeout=0.1)
    port.write(bytes([128, 148, 2, 7, 43]))  # 43 is Create 2 only
    assert read_for(port, 0.2) == b""
    c2 = open_sim("create2", timeout=0.1)
    c2.write(bytes([128, 148, 4, 100, 100, 100, 100]))  # n = 324 cannot be sent
    assert read_for(c2, 0.2) == b""
    assert c2.sim.stats.bad_requests == 1
