"""The run log: one JSON object per line, flushed as it is written, so a crash leaves every step so far.

Line kinds (key ``kind``): ``header`` (plan and mission summary, the planned path and speed profile),
``step`` (one per loop step), ``event`` (phase changes, faults, warnings) and ``summary`` (the result).
Every run that opened the log ends it with the summary line, refusals before the loop included; a log
cut short by a crash simply has no summary line; ``create-vc report`` says so. A failed write (a full
disk) never stops the run's stop path: the log goes quiet instead.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import IO, Any

from create_vc.errors import InputError

FORMAT = "create-vc/run@1"


def _clean(value: Any) -> Any:
    """JSON-safe copy: non-finite floats become None (JSON has no inf/NaN), floats rounded to 0.1 µm."""
    if isinstance(value, float):
        return round(value, 7) if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


class RunLog:
    """Writes the JSONL run log; a ``None`` path makes a log that records nothing (same interface)."""

    def __init__(self, path: str | Path | None) -> None:
        self.path = Path(path) if path is not None else None
        self._file: IO[str] | None = None
        if self.path is not None:
            if self.path.is_dir():
                raise InputError(f"--log {self.path}: is a folder; name a file for the run log")
            try:
                self._file = open(self.path, "w", encoding="utf-8")  # noqa: SIM115 - closed in close()
            except OSError as error:
                why = error.strerror or error
                raise InputError(f"--log {self.path}: cannot write the run log ({why})") from None

    def write(self, kind: str, **fields: Any) -> None:
        """Append one line ``{"kind": kind, ...fields}`` and flush it to the OS."""
        if self._file is None:
            return
        try:
            self._file.write(json.dumps(_clean({"kind": kind, **fields}), separators=(",", ":")) + "\n")
            self._file.flush()
        except OSError:
            self._file = None  # a full disk or a lost mount must not interrupt the stop path

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
