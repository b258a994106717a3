"""Fault injection: scheduled events (cliff, wheel drop, stream stop, disconnect, text) and byte faults.

Events are small frozen dataclasses handed to ``Simulator.schedule(time_s, event)``; they take effect
at the first 15 ms firmware tick at or after their time. Byte faults drop or corrupt each byte with
a given probability, drawing from the simulator's one seeded generator, so a run is repeatable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Cliff:
    """A cliff under one sensor (left, front_left, front_right, right) appears (on) or goes away."""

    sensor: str = "front_left"
    on: bool = True


@dataclass(frozen=True)
class WheelDrop:
    """A wheel (left, right, or the Create 1 caster) drops (on) or comes back down."""

    wheel: str = "left"
    on: bool = True


@dataclass(frozen=True)
class StopStream:
    """The firmware stops streaming (a new Stream or Resume command restarts it)."""


@dataclass(frozen=True)
class Disconnect:
    """The cable is pulled: the port fails from now on, the pty server closes."""


@dataclass(frozen=True)
class TextLine:
    """The firmware prints a text line into its output (``None``: a battery status line)."""

    text: str | None = None


Event = Cliff | WheelDrop | StopStream | Disconnect | TextLine


class ByteFaults:
    """Drops and corrupts bytes at the given rates (0 disables each)."""

    def __init__(self, rng: np.random.Generator, drop_rate: float = 0.0, corrupt_rate: float = 0.0) -> None:
        self._rng = rng
        self.drop_rate = drop_rate
        self.corrupt_rate = corrupt_rate
        self.dropped = 0
        self.corrupted = 0

    @property
    def active(self) -> bool:
        """True when any fault rate is non-zero."""
        return self.drop_rate > 0.0 or self.corrupt_rate > 0.0

    def apply(self, data: bytes) -> bytes:
        """The bytes as they come out of a faulty line."""
        if not data or not self.active:
            return data
        buf = np.frombuffer(data, dtype=np.uint8).copy()
        if self.corrupt_rate > 0.0:
            hit = self._rng.random(buf.size) < self.corrupt_rate
            count = int(hit.sum())
            if count:
                # XOR with a non-zero pattern so a corrupted byte always differs from the original.
                buf[hit] ^= self._rng.integers(1, 256, size=count, dtype=np.uint8)
                self.corrupted += count
        if self.drop_rate > 0.0:
            keep = self._rng.random(buf.size) >= self.drop_rate
            self.dropped += int(buf.size - keep.sum())
            buf = buf[keep]
        return buf.tobytes()


def battery_line(
    time_s: float, voltage_mv: int, current_ma: int, temperature_c: int, charge_mah: int, mode: int
) -> bytes:
    """A firmware-style battery status line (Create 2 prints one about once a second while the OI is off)."""
    minutes, seconds = divmod(int(time_s), 60)
    return (
        f"bat: min {minutes} sec {seconds} mV {voltage_mv} mA {current_ma} "
        f"tmp {temperature_c} mAH {charge_mah} mode {mode}\r\n"
    ).encode("ascii")
