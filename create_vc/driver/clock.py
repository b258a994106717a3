"""Clocks the driver waits on: the port's own (simulated time) or the monotonic wall clock.

Every wait in the driver goes through a Clock so a lockstep simulation, whose time advances only while
the client waits on the port, runs as fast as the host can compute.
"""

from __future__ import annotations

import time
from typing import Protocol, runtime_checkable


@runtime_checkable
class Clock(Protocol):
    """Seconds from an arbitrary origin, and a way to wait."""

    def now(self) -> float: ...

    def sleep(self, seconds: float) -> None: ...


class MonotonicClock:
    """The host's monotonic wall clock, for real serial ports."""

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)


def clock_for(port: object) -> Clock:
    """The port's ``clock`` attribute if it has one (the simulated port's time), else the wall clock."""
    clock = getattr(port, "clock", None)
    if (
        clock is not None
        and callable(getattr(clock, "now", None))
        and callable(getattr(clock, "sleep", None))
    ):
        return clock  # type: ignore[no-any-return]
    return MonotonicClock()
