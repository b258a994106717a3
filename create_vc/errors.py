"""The project's error types, each mapped to the exit code docs/design.md §5.3 assigns it.

Every error a user can cause or meet is one of these; the CLI prints ``str(error)`` as one line on
stderr and exits with ``error.exit_code``. Messages name the file, field or device and what to do.
"""

from __future__ import annotations


class CreateVcError(Exception):
    """Base of every error the command line reports as one line."""

    exit_code: int = 2


class InputError(CreateVcError):
    """Bad input: usage, a mission file or a plan file (exit code 2)."""

    exit_code = 2


class PlanningError(InputError):
    """The mission is well formed but has no safe plan (unreachable goal, failed certificate)."""


class SafetyStop(CreateVcError):
    """A mission aborted by a safety stop: bump, cliff, wheel drop, lost stream, ... (exit code 1)."""

    exit_code = 1


class DeviceError(CreateVcError):
    """A device or connection failure: no port, no answer, a disconnect (exit code 3)."""

    exit_code = 3
