"""Command line of create-vc: one module per subcommand, registered on the shared typer app.

Errors are reported as one line on stderr with the exit code of docs/design.md §5.3: 1 safety stop, 2 bad
input, 3 device or connection failure. ``--debug`` re-raises to show the traceback.
"""

from __future__ import annotations

import sys

from create_vc.cli.app import app, state
from create_vc.errors import CreateVcError

# Subcommand modules register themselves on `app` when imported (keep this list sorted).
from create_vc.cli import decode  # noqa: E402,F401  isort: skip
from create_vc.cli import plan  # noqa: E402,F401  isort: skip
from create_vc.cli import ports  # noqa: E402,F401  isort: skip
from create_vc.cli import report  # noqa: E402,F401  isort: skip
from create_vc.cli import run  # noqa: E402,F401  isort: skip
from create_vc.cli import sensors  # noqa: E402,F401  isort: skip
from create_vc.cli import sim  # noqa: E402,F401  isort: skip
from create_vc.cli import upload  # noqa: E402,F401  isort: skip

__all__ = ["app", "main"]


def main() -> None:
    """Console-script entry point: run the app, turning project errors into one-line messages."""
    try:
        app()
    except CreateVcError as error:
        if state.debug:
            raise
        print(f"create-vc: error: {error}", file=sys.stderr)
        sys.exit(error.exit_code)
    except KeyboardInterrupt:
        print("create-vc: interrupted", file=sys.stderr)
        sys.exit(130)
