"""Reading and writing the project's files: one-line errors on read, never a half-written file.

Every file a user names (missions, plans, run logs) is read through ``read_text`` so a missing or
unreadable file is one InputError naming it; every file create-vc writes (plans, figures, missions)
goes through ``write_atomic``: a temp file beside the target, fsync, then os.replace.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import yaml

from create_vc.errors import CreateVcError, InputError

#: Largest plan file read (bytes): a plan's samples are 0.05 s apart, ~50 bytes each, so 16 MB is hours of
#: driving; a bigger file is refused before it is read or parsed (a 45 MB plan once took 96 s and 1.1 GB).
MAX_PLAN_BYTES = 16 * 1024 * 1024
#: Largest mission file read (bytes): a mission is a few polygons; 2 MB is thousands of vertices.
MAX_MISSION_BYTES = 2 * 1024 * 1024
#: Deepest nesting of lists and mappings accepted in a plan or mission file (plans use 5 levels).
MAX_NESTING = 32
#: Longest run of digits accepted in a number (an IEEE double needs 17 significant digits; 1e308 is 309).
MAX_NUMBER_DIGITS = 400

_JSON_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"')
_LONG_NUMBER = re.compile(rb"[0-9]{%d,}" % (MAX_NUMBER_DIGITS + 1))
#: bytes.translate table: every digit to b"0", every other byte to b" ", so a run of more than
#: MAX_NUMBER_DIGITS digits is a substring test (a C search), not a regex tried at every digit (issue 17).
_DIGITS_AS_ZERO = bytes(0x30 if 0x30 <= code <= 0x39 else 0x20 for code in range(256))
_TOO_MANY_DIGITS = b"0" * (MAX_NUMBER_DIGITS + 1)


def read_text(path: str | os.PathLike[str], what: str, max_bytes: int | None = None) -> str:
    """The UTF-8 text of ``path``; InputError "<path>: cannot read the <what> (...)" otherwise.

    ``max_bytes`` refuses a bigger file before reading it (one line naming the size and the limit);
    a directory is refused by name.
    """
    source = os.fspath(path)
    try:
        if os.path.isdir(source):
            raise InputError(f"{source}: is a folder, not a {what}")
        if max_bytes is not None:
            size = os.stat(source).st_size
            if size > max_bytes:
                raise InputError(
                    f"{source}: {size / 1e6:.1f} MB is too big for a {what} "
                    f"(at most {max_bytes / 1e6:.0f} MB)"
                )
        with open(source, encoding="utf-8") as stream:
            return stream.read()
    except OSError as error:
        reason = str(error.strerror or error)
        raise InputError(f"{source}: cannot read the {what} ({reason[:1].lower() + reason[1:]})") from None
    except UnicodeDecodeError:
        raise InputError(f"{source}: not a text (UTF-8) file; expected a {what}") from None


def nesting_depth(data: bytes) -> int:
    """The deepest nesting of [ ] and { } in JSON (or flow YAML) text, strings skipped; linear time."""
    return _bracket_depth(_JSON_STRING.sub(b'""', data))


def _bracket_depth(bare: bytes) -> int:
    """nesting_depth of text whose strings are already emptied."""
    import numpy as np

    if b"[" not in bare and b"{" not in bare:  # no opening bracket: every running depth is <= 0
        return 0
    codes = np.frombuffer(bare, dtype=np.uint8)
    step = (np.isin(codes, (ord("["), ord("{"))).astype(np.int32)) - np.isin(codes, (ord("]"), ord("}")))
    return int(np.max(np.cumsum(step), initial=0))


def check_structure(text: str, source: str, what: str) -> None:
    """Refuse text nested deeper than MAX_NESTING or with a number longer than MAX_NUMBER_DIGITS digits,
    before any parser sees it (deep nesting exhausts the parsers' recursion; a 5000-digit integer
    makes Python's int conversion fail)."""
    data = text.encode("utf-8", "surrogatepass")
    bare = _JSON_STRING.sub(b'""', data)  # strings skipped by both checks
    depth = _bracket_depth(bare)
    if depth > MAX_NESTING:
        raise InputError(f"{source}: nested {depth} levels deep; a {what} needs at most {MAX_NESTING}")
    too_long = _TOO_MANY_DIGITS in bare.translate(_DIGITS_AS_ZERO)
    long_number = _LONG_NUMBER.search(bare) if too_long else None  # (where it is, for the message)
    if long_number is not None:
        line = data.count(b"\n", 0, long_number.start()) + 1
        raise InputError(
            f"{source}: line {line}: a number with more than {MAX_NUMBER_DIGITS} digits; not a {what} value"
        )


def parse_json(text: str, source: str, what: str) -> Any:
    """``json.loads`` behind the structure limits; every failure is one InputError naming ``source``."""
    check_structure(text, source, what)
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise InputError(
            f"{source}: line {error.lineno}, column {error.colno}: not valid JSON: {error.msg}"
        ) from None
    except (ValueError, RecursionError, OverflowError) as error:
        raise InputError(f"{source}: not a valid {what}: {' '.join(str(error).split())}") from None


def parse_yaml(text: str, source: str, what: str, loader: type[Any] | None = None) -> Any:
    """YAML (``loader``, default PyYAML's safe loader) behind the structure limits; every failure, a
    syntax error or a value the constructors reject (a date like 2026-02-30), is one InputError."""
    check_structure(text, source, what)
    try:
        return yaml.load(text, Loader=loader or yaml.SafeLoader)  # noqa: S506 - a safe loader either way
    except (RecursionError, ValueError, OverflowError) as error:
        raise InputError(f"{source}: not a valid {what}: {' '.join(str(error).split())}") from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        raise InputError(f"{source}: {where}YAML syntax error: {problem}") from None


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
