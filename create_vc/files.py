"""Reading and writing the project's files: one-line errors on read, never a half-written file.

Every file a user names (missions, plans, run logs) is read through ``read_text`` so a missing or
unreadable file is one InputError naming it; every file create-vc writes (plans, figures, missions)
goes through ``write_atomic``: a temp file beside the target, fsync, then os.replace.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

from create_vc.errors import CreateVcError, InputError


def read_text(path: str | os.PathLike[str], what: str) -> str:
    """The UTF-8 text of ``path``; InputError "<path>: cannot read the <what> (...)" otherwise."""
    source = os.fspath(path)
    try:
        with open(source, encoding="utf-8") as stream:
            return stream.read()
    except OSError as error:
        reason = str(error.strerror or error)
        raise InputError(f"{source}: cannot read the {what} ({reason[:1].lower() + reason[1:]})") from None
    except UnicodeDecodeError:
        raise InputError(f"{source}: not a text (UTF-8) file; expected a {what}") from None


def write_atomic(
    path: str | os.PathLike[str], write: Callable[[IO[bytes]], object], what: str = "file"
) -> None:
    """Write a file through ``write`` into a temp file beside it, then os.replace: never half-written."""
    target = Path(os.fspath(path))
    directory = target.parent if str(target.parent) else Path(".")
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    except OSError as error:
        raise InputError(f"{target}: cannot write the {what} ({error.strerror or error})") from None
    try:
        os.chmod(tmp_name, 0o666 & ~_current_umask())  # mkstemp makes 0600; give the usual mode
        with os.fdopen(fd, "wb") as stream:
            write(stream)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(tmp_name, target)
    except CreateVcError:
        _unlink(tmp_name)
        raise
    except OSError as error:
        _unlink(tmp_name)
        raise InputError(f"{target}: cannot write the {what} ({error.strerror or error})") from None
    except BaseException:
        _unlink(tmp_name)
        raise


def write_text_atomic(path: str | os.PathLike[str], text: str, what: str = "file") -> None:
    """``write_atomic`` for a text file (UTF-8)."""
    data = text.encode("utf-8")
    write_atomic(path, lambda stream: stream.write(data), what)


def _current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _unlink(name: str) -> None:
    try:
        os.unlink(name)
    except OSError:
        pass
