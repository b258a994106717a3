"""Receive batching of a USB serial adapter: robot bytes reach the host in packets, not one by one.

An FTDI chip (the iRobot Create 2 cable) collects received bytes and hands them to the host when its
latency timer expires (16 ms by default on Linux, ``/sys/bus/usb-serial/devices/<tty>/latency_timer``)
or when a USB packet is full (64 bytes less 2 status bytes: 62 data bytes); FTDI application note
AN232B-04 describes both rules. Modelled here: a batch opens when its first byte has arrived on the line
and is released ``batch_s`` later, or as soon as ``packet_bytes`` have arrived, whichever is first.
Low-latency mode (pyserial ``set_low_latency_mode``; ftdi_sio then sets the timer to 1 ms) is
``batch_s = 0.001``.
"""

from __future__ import annotations

from create_vc.sim.wire import Line

#: FTDI's default latency timer (s) and a full-speed USB packet's data bytes.
FTDI_LATENCY_S = 0.016
FTDI_PACKET_BYTES = 62
#: The timer in low-latency mode (ftdi_sio sets latency_timer to 1 ms).
LOW_LATENCY_S = 0.001


class UsbBatcher:
    """Releases the line's bytes to the host batch by batch (see the module docstring)."""

    def __init__(self, line: Line, batch_s: float, packet_bytes: int = FTDI_PACKET_BYTES) -> None:
        self.line = line
        self.batch_s = batch_s
        self.packet_bytes = packet_bytes
        self.batches = 0

    def _release(self, first: int) -> tuple[float, int] | None:
        """(release time, byte count) of the batch starting at the line's ``first``-th pending byte."""
        line = self.line
        opened = line.due_time(first)
        if opened is None:
            return None
        timer = opened + self.batch_s
        full = line.due_time(first + self.packet_bytes - 1)
        if full is not None and full <= timer:
            return full, self.packet_bytes
        count = min(line.count_due_by(timer) - (first - 1), self.packet_bytes)
        return timer, count

    def take(self, now_s: float) -> bytes:
        """Every byte whose batch has been released by ``now_s``."""
        out: list[bytes] = []
        while True:
            batch = self._release(1)
            if batch is None or batch[0] > now_s + 1e-12:
                break
            release, count = batch
            data = self.line.take(release, count)
            if not data:
                break
            self.batches += 1
            out.append(data)
        return b"".join(out)

    def due_time(self, count: int) -> float | None:
        """When ``count`` more bytes will have reached the host, if that many are on the line already."""
        if count > self.line.pending:
            return None
        done = 0
        while done < count:
            batch = self._release(done + 1)
            if batch is None:
                return None
            release, size = batch
            done += max(size, 1)
            if done >= count:
                return release
        return None

    def next_release_s(self) -> float | None:
        """When the batch now open is released (None: nothing on the line)."""
        batch = self._release(1)
        return batch[0] if batch is not None else None
