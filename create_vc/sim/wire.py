"""The serial line between host and robot: when each byte arrives, at 10 bits per byte.

Both directions run at the robot's baud. The robot's transmitter sends one chunk after another; a
chunk queued while the line is busy waits (a Sensors reply during a stream goes out after the frame
being sent). The transmit buffer is finite (``tx_buffer`` bytes): when a stream outgrows the baud
the backlog fills it, frames come late, and then the tail of each new chunk is lost, so frames
arrive truncated and fail their checksum, the way an overloaded Create's stream "eventually corrupts".
"""

from __future__ import annotations

from collections import deque

#: Bits on the wire per byte: start + 8 data + stop (8N1).
BITS_PER_BYTE = 10

_EPS = 1e-12


class Line:
    """Robot-to-host bytes in flight, each due at the time its last bit arrives."""

    def __init__(self, baud: int, tx_buffer_bytes: int = 256) -> None:
        self.byte_time_s = BITS_PER_BYTE / baud
        self.tx_buffer_bytes = tx_buffer_bytes
        self._chunks: deque[list] = deque()  # [due time of byte 0, byte time, data, next index]
        self._tx_free_s = 0.0
        self.pending = 0
        self.lost_bytes = 0

    def set_baud(self, baud: int) -> None:
        """Later chunks go out at this rate."""
        self.byte_time_s = BITS_PER_BYTE / baud

    def send(self, data: bytes, now_s: float) -> None:
        """Queue bytes the robot transmits at ``now_s`` (after whatever is still going out)."""
        if not data:
            return
        bt = self.byte_time_s
        start = self._tx_free_s if self._tx_free_s > now_s else now_s
        backlog = int((start - now_s) / bt + 0.5)
        room = self.tx_buffer_bytes - backlog
        if len(data) > room:
            self.lost_bytes += len(data) - max(room, 0)
            if room <= 0:
                return
            data = data[:room]
        self._chunks.append([start + bt, bt, data, 0])
        self._tx_free_s = start + len(data) * bt
        self.pending += len(data)

    def take(self, now_s: float, limit: int | None = None) -> bytes:
        """Remove and return every byte that has fully arrived by ``now_s`` (at most ``limit`` of them)."""
        chunks = self._chunks
        if not chunks or chunks[0][0] > now_s + _EPS:
            return b""
        out = []
        left = limit if limit is not None else -1
        while chunks and left != 0:
            chunk = chunks[0]
            first, bt, data, pos = chunk
            if first + pos * bt > now_s + _EPS:
                break
            end = int((now_s + _EPS - first) / bt) + 1
            if left > 0 and end - pos > left:
                end = pos + left
            size = len(data)
            if end >= size:
                out.append(data[pos:] if pos else data)
                self.pending -= size - pos
                if left > 0:
                    left -= size - pos
                chunks.popleft()
                continue
            out.append(data[pos:end])
            self.pending -= end - pos
            chunk[3] = end
            break
        return out[0] if len(out) == 1 else b"".join(out)

    def due_time(self, count: int) -> float | None:
        """When ``count`` more bytes will have arrived; None if fewer are queued."""
        if count > self.pending:
            return None
        for first, bt, data, pos in self._chunks:
            left = len(data) - pos
            if count <= left:
                return first + (pos + count - 1) * bt
            count -= left
        return None

    def count_due_by(self, time_s: float) -> int:
        """How many queued bytes will have fully arrived by ``time_s``."""
        count = 0
        for first, bt, data, pos in self._chunks:
            if first + pos * bt > time_s + _EPS:
                break
            end = min(int((time_s + _EPS - first) / bt) + 1, len(data))
            count += end - pos
            if end < len(data):
                break
        return count

    def clear(self) -> None:
        """Forget everything in flight (the cable was pulled)."""
        self._chunks.clear()
        self.pending = 0
