"""Plain option values skip pydantic (create_vc.cli.app._LeanCoercion, issue 17) and come out as typer's
own coercion gives them; anything else, errors included, is still typer's."""

from __future__ import annotations

import subprocess
import sys
from typing import Literal

import typer
from typer.core import TyperOption
from typer.testing import CliRunner

from create_vc.cli import app
from create_vc.cli.app import CreateVcGroup, _LeanOption, _plain_value

runner = CliRunner()


def _descriptor(annotation: object, **info: object) -> typer.models.ParameterInfo:
    """A stand-in for typer's TypeDescriptor: the three fields _plain_value reads."""

    class Desc:
        pass

    desc = Desc()
    desc.annotation = annotation  # type: ignore[attr-defined]
    desc.file_annotation = None  # type: ignore[attr-defined]
    desc.parameter_info = typer.models.OptionInfo(**info)  # type: ignore[attr-defined, arg-type]
    return desc  # type: ignore[return-value]


def test_plain_value_takes_only_values_that_need_no_conversion() -> None:
    assert _plain_value(_descriptor(str), "a b", None) == "a b"
    choice = _descriptor(Literal["exact", "paper"])
    assert _plain_value(choice, "paper", None) == "paper"
    assert _plain_value(choice, "Paper", None) is None  # typer decides (and words the error)
    assert _plain_value(choice, "bogus", None) is None
    assert _plain_value(_descriptor(Literal["exact", "paper"], case_sensitive=False), "paper", None) is None
    assert _plain_value(_descriptor(int), "3", None) is None
    assert _plain_value(_descriptor(str, parser=str.upper), "a", None) is None


def test_values_are_the_same_as_typers_own_coercion() -> None:
    """One small app, parsed with typer's coercion and with the lean one: the same values."""
    seen: list[dict[str, object]] = []
    small = typer.Typer(cls=CreateVcGroup)

    @small.command()
    def go(
        name: str = typer.Argument(...),
        cost: Literal["exact", "paper"] = typer.Option("exact", "--cost"),
        out: str | None = typer.Option(None, "--out"),
        n: int = typer.Option(2, "--n"),
        flag: bool = typer.Option(False, "--flag"),
    ) -> None:
        seen.append({"name": name, "cost": cost, "out": out, "n": n, "flag": flag})

    @small.command()
    def other() -> None:
        pass

    args = ["go", "x y", "--cost", "paper", "--n", "5", "--flag"]
    lean = runner.invoke(small, args)
    assert lean.exit_code == 0, lean.output
    command = typer.main.get_command(small)
    params = command.commands["go"].params  # type: ignore[attr-defined]
    assert any(type(p) is _LeanOption for p in params)
    for p in params:  # back to typer's own classes: its coercion for every value
        if type(p) is _LeanOption:
            p.__class__ = TyperOption
    command.main(args=args, standalone_mode=False)
    assert seen[0] == seen[1] == {"name": "x y", "cost": "paper", "out": None, "n": 5, "flag": True}


def test_a_bad_choice_keeps_typers_message() -> None:
    result = runner.invoke(app, ["plan", "m.yaml", "--cost", "bogus"])
    assert result.exit_code == 2
    assert "'bogus' is not one of 'exact', 'paper', 'speedgraph'" in result.output


def test_plan_start_up_does_not_import_pydantic() -> None:
    code = (
        "import sys, create_vc.cli\n"
        "sys.argv = ['create-vc', 'plan', '/nonexistent/m.yaml', '--cost', 'paper', '--out', 'p.json']\n"
        "try:\n    create_vc.cli.main()\nexcept SystemExit as e:\n    code = e.code\n"
        "print(code, 'pydantic' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["2", "False"], out.stdout + out.stderr
