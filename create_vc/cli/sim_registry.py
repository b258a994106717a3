"""Which pseudo-terminals `create-vc sim` is serving, and with what robot: one small JSON file per pty.

`create-vc sim` writes the file when it starts and removes it when it stops; a device command that gets
no answer reads it to name a model or baud mismatch directly instead of listing the usual causes. A
record counts only while its process is alive and the device it names is the same character device
(pty numbers are reused), so a stale file from a killed server is ignored, never believed.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path


@dataclass(frozen=True)
class SimRecord:
    """What one `create-vc sim` process serves on one pty."""

    device: str  # the pty slave, e.g. /dev/pts/5
    model: str  # create1 | create2
    baud: int  # the simulated robot's rate at power-on
    mission: str | None  # the mission file, or None for an empty world
    pid: int


def registry_dir() -> Path:
    """Per-user folder of the records: $XDG_RUNTIME_DIR/create-vc-sim, else <tmp>/create-vc-sim-<uid>."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime and os.path.isdir(runtime):
        return Path(runtime) / "create-vc-sim"
    return Path(tempfile.gettempdir()) / f"create-vc-sim-{os.getuid()}"


def _record_path(device: str) -> Path:
    return registry_dir() / (os.path.realpath(device).strip("/").replace("/", "_") + ".json")


def write_record(record: SimRecord) -> Path:
    """Register a served pty; returns the file to remove when serving stops."""
    folder = registry_dir()
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    path = _record_path(record.device)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(asdict(record)), encoding="utf-8")
    os.replace(tmp, path)
    return path


def remove_record(path: Path) -> None:
    """Forget a served pty (missing is fine: the folder may have been cleaned)."""
    try:
        path.unlink()
    except FileNotFoundError:
        pass


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def find_record(device: str) -> SimRecord | None:
    """The live `create-vc sim` record of ``device`` (a path or symlink to a pty), else None."""
    if "://" in device:
        return None
    try:
        data = json.loads(_record_path(device).read_text(encoding="utf-8"))
        record = SimRecord(**data)
    except (OSError, ValueError, TypeError):
        return None
    if not _alive(record.pid):
        return None
    try:
        if os.stat(record.device).st_rdev != os.stat(device).st_rdev:
            return None
    except OSError:
        return None
    return record
