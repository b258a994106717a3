"""Stop signals for the device commands: SIGINT, SIGTERM, SIGHUP and SIGQUIT all take the Ctrl-C path.

`kill`, `timeout`, a systemd stop or a dropped SSH session send SIGTERM/SIGHUP, not SIGINT; Python's
default for those ends the process at once, with the last Drive still in force on the robot. Inside
``StopSignals`` every one of them is turned into ``StopSignal`` (a KeyboardInterrupt, so every existing
Ctrl-C path stops the wheels), raised once: a second signal during the stop is recorded and ignored, so
it cannot cut the stop short. Loops that poll ``received`` (the executive's, once per frame) can ask for
the signal to be only recorded (``raising=False``), so it never lands in the middle of driver I/O.
"""

from __future__ import annotations

import functools
import signal
import sys
from collections.abc import Callable
from types import FrameType, TracebackType
from typing import Any

from create_vc.errors import SafetyStop
from create_vc.startup_signals import STOP_SIGNALS, StopSignal, _pending, install_early, started

__all__ = [
    "STOP_SIGNALS",
    "StopSignal",
    "StopSignals",
    "active",
    "install_early",
    "started",
    "stops_on_signals",
]


class StopSignals:
    """Context manager: the stop signals raise StopSignal once (or are only recorded); restores on exit.

    ``raising`` may be switched off while a loop polls ``received`` itself; switching it back on
    raises at once if a signal came in the meantime (``check()``).
    """

    def __init__(self, raising: bool = True) -> None:
        self.raising = raising
        self.received: str | None = None
        self.count = 0
        self.handled = False  # set by a command whose own stop path already reported the signal
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopSignals:
        if _pending:  # a signal while the program was starting: this command stops at once
            self.received = _pending.pop()
        for sig in STOP_SIGNALS:
            try:
                self._previous[sig] = signal.signal(sig, self._handle)
            except (ValueError, OSError):  # not the main thread, or not on this platform
                pass
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self.received is not None:
            # Keep ignoring stop signals until the process exits: the one-line report and the exit
            # code must not be cut short by a second signal (a user pressing Ctrl-C again).
            self._previous.clear()
            return
        for sig, handler in self._previous.items():
            try:
                signal.signal(sig, handler)
            except (ValueError, OSError):
                pass
        self._previous.clear()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.count += 1
        if self.received is not None:
            return  # already stopping: a second signal must not interrupt the stop
        self.received = signal.Signals(signum).name
        if self.raising:
            raise StopSignal(self.received)

    def poll(self) -> str | None:
        """The name of the stop signal received so far (None: none); for loops that check every step."""
        return self.received

    def check(self) -> None:
        """Raise StopSignal now if a signal was recorded while not raising (and not yet handled)."""
        if self.received is not None and not self.handled:
            raise StopSignal(self.received)

    def reason(self) -> str | None:
        """The run's stop reason for the received signal, or None."""
        return StopSignal(self.received).reason if self.received is not None else None


_active: list[StopSignals] = []


def active() -> StopSignals | None:
    """The StopSignals of the device command running now (None outside one)."""
    return _active[-1] if _active else None


def stops_on_signals(
    *, exit_code: int = 1, raising: bool = True, what: str = "the robot was stopped and left in Passive"
) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Decorate a device command: stop signals take its Ctrl-C path; one escaping ends it in one line.

    With ``exit_code`` 1 an escaping StopSignal becomes a SafetyStop (exit 1); with 0 the command ends
    normally after printing the line on stderr (``sensors --watch``, whose Ctrl-C is its normal end).
    """

    def decorate(command: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(command)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            with StopSignals(raising=raising) as signals:
                _active.append(signals)
                try:
                    if signals.raising:
                        signals.check()  # a signal while starting stops the command before it begins
                    result = command(*args, **kwargs)
                    signals.check()  # a signal recorded (not raised) on the way out still counts
                    return result
                except StopSignal as stop:
                    line = f"{stop.reason}: {what}"
                    if exit_code == 0:
                        _say(f"create-vc: {line}")
                        return None
                    raise SafetyStop(line) from None
                finally:
                    _active.remove(signals)

        return wrapper

    return decorate


def _say(line: str) -> None:
    """Print a line on stderr; a terminal that went away with the SSH session must not raise."""
    try:
        print(line, file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass
