"""The typer application object, the options every subcommand shares, and how usage errors look.

Subcommand modules in this package import ``app`` from here and register with ``@app.command()``;
``create_vc.cli`` imports them all and provides ``main``, the console-script entry point.

Help is click's plain layout (flags shown as flags, values as one upper-case METAVAR, choices as
``[a|b]``), ``-h`` is ``--help`` everywhere, shell completion is on, and a usage error is one line on
stderr with a pointer to ``--help`` and exit code 2, like every other create-vc error.
"""

from __future__ import annotations

import functools
import sys
import typing
from collections.abc import Callable, Sequence
from typing import Any

import typer
from typer import _click as click  # typer vendors click; its exceptions live here
from typer.core import TyperArgument, TyperGroup, TyperOption

from create_vc.errors import DeviceError

#: ``-h`` beside ``--help``; inherited by every subcommand's context.
CONTEXT_SETTINGS: dict[str, Any] = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


def usage_error_line(error: click.exceptions.UsageError) -> str:
    """One line for a usage error: the command, the problem, and where the help is."""
    ctx = error.ctx
    command = ctx.command_path if ctx is not None else "create-vc"
    message = " ".join(error.format_message().split()).rstrip(".")
    return f"{command}: error: {message} (see '{command} --help')"


class _LeanCoercion:
    """typer's coercion of one parameter's value, without pydantic for the plain cases.

    typer (0.29) coerces every value through a pydantic TypeAdapter built on first use; importing
    pydantic and building the adapters cost about 0.1 s of every ``create-vc plan`` start (issue 17).
    The values that need no conversion come out as typer's own coercion gives them: an absent value
    (None), a str for a ``str`` parameter, and a str that is exactly one of a ``Literal`` of strs
    (case-sensitive, no token normalization). Everything else, errors included (so their messages
    stay typer's), goes to typer's coercion.
    """

    def __init__(self, full: Callable[[], Any]) -> None:
        self._full = full  # typer's own coercion object, built only when needed

    def coerce(self, value: Any, param: Any, ctx: Any) -> Any:
        multi = param.multiple or param.nargs == -1
        if not multi:
            if value is None:
                return None
            if type(value) is str:
                plain = _plain_value(param.type_descriptor, value, ctx)
                if plain is not None:
                    return plain
        return self._full().coerce(value, param=param, ctx=ctx)


def _plain_value(desc: Any, value: str, ctx: Any) -> str | None:
    """``value`` as typer coerces it when that is no conversion at all (see _LeanCoercion), else None."""
    info = desc.parameter_info
    if info.parser is not None or desc.file_annotation is not None:
        return None
    annotation = desc.annotation
    if annotation is str:
        return value
    if typing.get_origin(annotation) is typing.Literal and info.case_sensitive and (
        ctx is None or ctx.token_normalize_func is None
    ):
        for choice in typing.get_args(annotation):
            if type(choice) is str and choice == value:
                return choice
    return None


def _lean(param: Any, full: Callable[[], Any]) -> _LeanCoercion:
    """The parameter's _LeanCoercion (made once), falling back on ``full``, typer's coercion."""
    lean = param.__dict__.get("_lean_coercion")
    if lean is None:
        lean = param.__dict__["_lean_coercion"] = _LeanCoercion(full)
    return lean


class _LeanOption(TyperOption):
    """An option whose plain values skip pydantic (_LeanCoercion)."""

    def get_runtime_param(self) -> Any:  # typer's hook for the parameter's coercion object
        return _lean(self, super().get_runtime_param)


class _Argument(TyperArgument):
    """A positional argument shown the click way: ``NAME`` (required) or ``[NAME]``, no type tag; its
    plain values skip pydantic (_LeanCoercion)."""

    def get_runtime_param(self) -> Any:
        return _lean(self, super().get_runtime_param)

    def _usage_display_name(self) -> str:
        name = self.display_name_raw
        if self.nargs != 1 and not name.endswith("..."):
            name += "..."
        return name if self.required else f"[{name}]"

    def display_type_rich(self, ctx: click.Context) -> str | None:
        return None


def _type_metavar(param: TyperOption) -> str:
    """The metavar of a value option without one: its choices as [a|b], else its type in capitals."""
    desc = param.type_descriptor
    if desc.is_choice:
        return "[" + "|".join(str(getattr(c, "value", c)) for c in desc.choices or ()) + "]"
    annotation = desc.annotation
    element = typing.get_args(annotation)[0] if desc.is_list and typing.get_args(annotation) else annotation
    names = {int: "N", float: "NUMBER", str: "TEXT"}
    return "PATH" if desc.is_path else names.get(element, "VALUE")  # type: ignore[call-overload]


def unify_metavars(command: click.Command) -> None:
    """One metavar style in every help text: arguments in capitals, values as METAVAR or [a|b]."""
    for param in command.params:
        if isinstance(param, TyperArgument):
            param.__class__ = _Argument
            if param.metavar is None and param.name:
                param.metavar = param.name.upper()
        elif isinstance(param, TyperOption) and not (param.is_flag or param.count) and param.metavar is None:
            param.metavar = _type_metavar(param)


def lean_coercion(command: click.Command) -> None:
    """Let the command's options coerce plain values without pydantic (_LeanCoercion), its help option
    too (made on first use); its arguments already do (``unify_metavars`` makes them _Argument)."""
    for param in command.params:
        if type(param) is TyperOption:
            param.__class__ = _LeanOption
    if "get_help_option" in vars(command):
        return
    made = command.get_help_option

    def get_help_option(ctx: click.Context) -> Any:
        option = made(ctx)
        if type(option) is TyperOption:
            option.__class__ = _LeanOption
        return option

    setattr(command, "get_help_option", get_help_option)  # noqa: B010 - an instance's own method


def explain_device_errors(command: click.Command) -> None:
    """Wrap a subcommand so a silent robot's DeviceError names the likely causes (create_vc.cli.no_answer)."""
    callback = command.callback
    if callback is None:
        return

    @functools.wraps(callback)
    def wrapped(**params: Any) -> Any:
        try:
            return callback(**params)
        except DeviceError as error:
            from create_vc.cli.no_answer import explain

            explained = explain(error, params)
            if explained is error:
                raise
            raise explained from error

    command.callback = wrapped


class CreateVcGroup(TyperGroup):
    """The top-level command group: click's own error printing replaced by create-vc's one-line form."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        for command in self.commands.values():
            unify_metavars(command)
            lean_coercion(command)
            explain_device_errors(command)

    def main(  # type: ignore[override]
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        lean_coercion(self)  # here: typer adds the completion options after __init__
        try:
            result = super().main(
                args=args, prog_name=prog_name, complete_var=complete_var, standalone_mode=False, **extra
            )
        except click.exceptions.UsageError as error:
            if not standalone_mode:
                raise
            if type(error).__name__ == "NoArgsIsHelpError":  # bare `create-vc`: show the help itself
                error.show()
            else:
                print(usage_error_line(error), file=sys.stderr)
            sys.exit(error.exit_code)
        except click.exceptions.ClickException as error:
            if not standalone_mode:
                raise
            print(f"create-vc: error: {error.format_message()}", file=sys.stderr)
            sys.exit(error.exit_code)
        except typer.Abort:
            if not standalone_mode:
                raise
            print("create-vc: interrupted", file=sys.stderr)
            sys.exit(130)
        if not standalone_mode:
            return result
        sys.exit(result if isinstance(result, int) else 0)


app = typer.Typer(
    name="create-vc",
    cls=CreateVcGroup,
    help="Plan fast, provably safe paths for an iRobot Create with the vc-method, and drive them.",
    no_args_is_help=True,
    add_completion=True,
    rich_markup_mode=None,
    context_settings=CONTEXT_SETTINGS,
    pretty_exceptions_enable=False,
)


class _State:
    """Process-wide CLI settings set by the top-level options."""

    debug: bool = False


state = _State()


def _show_version(value: bool) -> None:
    if value:
        from create_vc import __version__  # looked up only here (create_vc.__getattr__)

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
