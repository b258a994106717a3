"""The simulated serial line: order, timing at 10 bits per byte, and the finite transmit buffer."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.sim.wire import Line


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0.0, 0.01), st.binary(min_size=1, max_size=40)), min_size=1, max_size=20),
    st.lists(st.floats(0.0, 0.01), max_size=20),
)
def test_bytes_arrive_in_order_and_never_early(sends, reads) -> None:
    line = Line(115200, tx_buffer_bytes=1 << 20)
    bt = 10 / 115200
    t = 0.0
    sent = bytearray()
    got = bytearray()
    events = sorted([(dt, "send", data) for dt, data in sends] + [(dt, "read", b"") for dt in reads])
    for at, kind, data in events:
        t = max(t, at)
        if kind == "send":
            line.send(data, t)
            sent += data
        else:
            got += line.take(t)
            # Everything taken by t was sent at least one byte time per byte earlier.
            assert len(got) <= len(sent)
            assert len(got) <= int(t / bt + 1e-6) + 1 or len(got) == 0
    got += line.take(t + len(sent) * bt + 1.0)
    assert bytes(got) == bytes(sent)
    assert line.pending == 0


def test_due_time_and_the_transmit_buffer_limit() -> None:
    line = Line(10_000, tx_buffer_bytes=8)  # 1 ms per byte
    line.send(b"abcdef", 0.0)
    assert line.due_time(1) == pytest.approx(0.001) and line.due_time(6) == pytest.approx(0.006)
    assert line.due_time(7) is None
    line.send(b"ghijk", 0.0)  # only 2 of these fit behind the 6 still queued
    assert line.lost_bytes == 3
    assert line.take(0.0035) == b"abc"
    assert line.take(1.0) == b"defgh"
