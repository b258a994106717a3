"""The two clocks of the simulated robot: lockstep (simulated time, advanced by waiting) and realtime.

Both expose ``now() -> float`` (seconds since the clock started) and ``sleep(seconds)``. A lockstep
sleep advances simulated time at once and lets every listener (the Simulator) catch up, so a driver
that sleeps through ``port.clock`` runs a minute of driving in well under a second, repeatably.
"""

from __future__ import annotations

import time
from collections.abc import Callable


class LockstepClock:
    """Simulated time that moves only when someone waits on it (sleep, or a read on the port)."""

    kind = "lockstep"

    def __init__(self, start_s: float = 0.0) -> None:
        self._now = float(start_s)
        self._listeners: list[Callable[[float], None]] = []

    def now(self) -> float:
        """Simulated seconds."""
        return self._now

    def sleep(self, seconds: float) -> None:
        """Advance simulated time by ``seconds`` (negative or NaN counts as 0)."""
        if seconds > 0.0:
            self.advance_to(self._now + seconds)

    def advance_to(self, time_s: float) -> None:
        """Move time forward to ``time_s`` (never backward) and tell the listeners."""
        if time_s > self._now:
            self._now = time_s
            for listener in self._listeners:
                listener(time_s)

    def subscribe(self, listener: Callable[[float], None]) -> None:
        """Call ``listener(now)`` after every advance (the Simulator runs its model up to ``now``)."""
        self._listeners.append(listener)


class RealtimeClock:
    """Wall-clock time (monotonic), zero when the clock is made."""

    kind = "realtime"

    def __init__(self) -> None:
        self._t0 = time.monotonic()

    def now(self) -> float:
        """Seconds since the clock was made."""
        return time.monotonic() - self._t0

    def sleep(self, seconds: float) -> None:
        """Sleep for real."""
        if seconds > 0.0:
            time.sleep(seconds)

    def subscribe(self, listener: Callable[[float], None]) -> None:
        """Realtime has no advance events; the Simulator catches up whenever it is touched."""


Clock = LockstepClock | RealtimeClock
