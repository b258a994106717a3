"""Stop signals from the program's first line: the signal set, StopSignal, and the start-up recorder.

Imported by ``create_vc/__init__`` before anything else (stdlib only), so a Ctrl-C, SIGTERM or SIGHUP
while the program is still importing is recorded for the command (create_vc.cli.signals) instead of
ending it with a traceback (exit -2/130) in the middle of an import.
"""

from __future__ import annotations

import os
import signal
import sys
from types import FrameType

#: The signals that mean "stop now" to a device command (SIGINT: Ctrl-C; SIGQUIT: Ctrl-\).
STOP_SIGNALS: tuple[signal.Signals, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT") if hasattr(signal, name)
)


class StopSignal(KeyboardInterrupt):
    """A stop signal arrived: the Ctrl-C path, with the signal's name (``SIGTERM``) for the message."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.name = name

    @property
    def reason(self) -> str:
        """How a run that ended this way describes it: "interrupted (Ctrl-C)" or "interrupted (SIGTERM)"."""
        return f"interrupted ({'Ctrl-C' if self.name == 'SIGINT' else self.name})"


#: A stop signal that came while the program was still starting (imports), before a command ran.
_pending: list[str] = []
_early_raising = [False]


def _early_handler(signum: int, frame: FrameType | None) -> None:
    name = signal.Signals(signum).name
    if not _pending:
        _pending.append(name)
        if _early_raising[0]:
            raise StopSignal(name)


def install_early(force: bool = False) -> None:
    """Record stop signals from the first line of the program on (the imports take ~0.5 s), so one in
    that window is neither lost nor a traceback; the command's StopSignals takes it over.

    Only for the command line (`create-vc`, `python -m create_vc`): a program that imports create_vc
    as a library keeps its own signal handling.
    """
    if not force and os.path.basename(sys.argv[0] if sys.argv else "") not in ("create-vc", "-m"):
        return
    for sig in STOP_SIGNALS:
        try:
            signal.signal(sig, _early_handler)
        except (ValueError, OSError):
            pass


def started(raising: bool = True) -> str | None:
    """The imports are done: from now a stop signal raises StopSignal (so `plan` is interrupted as
    before), unless ``raising`` is False (a device command, whose own StopSignals takes the recorded
    signal over). Returns the signal that came while starting, if any."""
    _early_raising[0] = raising
    return _pending[0] if _pending else None


