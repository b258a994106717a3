"""Property test of the driver's stream reading: clean frames among garbage, under any read chunking."""

from __future__ import annotations

from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.driver import Create
from firmware_protocol.stream import encode_frame_from

IDS = (7, 19, 20, 35)


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += max(seconds, 0.0)


class ScriptedPort:
    """A port whose robot answers a Stream request with a fixed byte script, served in given chunk sizes."""

    name = "scripted"

    def __init__(self, script: bytes, chunks: list[int]) -> None:
        self.clock = FakeClock()
        self.baudrate = 57600
        self.timeout: float | None = 0.1
        self._script = script
        self._chunks = chunks
        self._rx = bytearray()

    def write(self, data: bytes) -> int:
        if data[:1] == b"\x94":  # Stream: the robot starts talking
            self._rx += self._script
        return len(data)

    @property
    def in_waiting(self) -> int:
        return 0  # force the driver's blocking-read path, chunked below

    def read(self, size: int = 1) -> bytes:
        chunk = self._chunks.pop(0) if self._chunks else size
        n = max(1, min(size, chunk))
        out = bytes(self._rx[:n])
        del self._rx[:n]
        self.clock.sleep(0.001 if out else (self.timeout or 0.0))
        return out

    def reset_input_buffer(self) -> None:
        self._rx.clear()

    def flush(self) -> None:
        pass

    def close(self) -> None:
        pass


frame_values = st.fixed_dictionaries(
    {
        7: st.integers(0, 31),
        19: st.integers(-32768, 32767),
        20: st.integers(-32768, 32767),
        35: st.integers(0, 3),
    }
)
garbage = st.one_of(
    st.binary(max_size=40),
    st.sampled_from(
        [b"bat: min 0 sec 0 mV 16000\r\n", b"\x13", b"\x13\x0b", b"\x13\x0b\x07\x00", b"Soft reset!\n"]
    ),
)


@settings(max_examples=60, deadline=None)
@given(
    frames=st.lists(frame_values, min_size=1, max_size=12),
    junk=st.lists(garbage, min_size=13, max_size=13),
    chunks=st.lists(st.integers(1, 60), max_size=200),
)
def test_every_clean_frame_comes_out_in_order(
    frames: list[dict[int, int]], junk: list[bytes], chunks: list[int]
) -> None:
    script = bytearray(junk[0])
    for i, values in enumerate(frames):
        script += encode_frame_from("create1", IDS, values)
        script += junk[i + 1]
    port: Any = ScriptedPort(bytes(script), chunks)
    robot = Create(port, model="create1", timeout_s=0.1)
    robot.start_stream(list(IDS))
    got = []
    for _ in frames:
        got.append(robot.read_frame().values)
    assert got == frames
    assert robot.stream_stats.frames == len(frames)
    robot.close()
