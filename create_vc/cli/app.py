"""The typer application object and the options every subcommand shares.

Subcommand modules in this package import ``app`` from here and register with ``@app.command()``;
``create_vc.cli`` imports them all and provides ``main``, the console-script entry point.
"""

from __future__ import annotations

import typer

from create_vc import __version__

app = typer.Typer(
    name="create-vc",
    help="Plan fast, provably safe paths for an iRobot Create with the vc-method, and drive them.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


class _State:
    """Process-wide CLI settings set by the top-level options."""

    debug: bool = False


state = _State()


def _show_version(value: bool) -> None:
    if value:
        typer.echo(f"create-vc {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: bool | None = typer.Option(
        None, "--version", callback=_show_version, is_eager=True, help="Show the version and exit."
    ),
    debug: bool = typer.Option(False, "--debug", help="Show a traceback on errors."),
) -> None:
    """create-vc: vc-method planning and a safe executive for the iRobot Create 1 and Create 2."""
    state.debug = debug
