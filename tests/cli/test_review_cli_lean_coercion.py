"""Review of issue 17's _LeanCoercion on the real create-vc commands: for every option of every command
and a spread of good and bad values, the values the command receives, the exit code and the text are the
same as with typer's own coercion for every value (the lean path switched off), and a usage error is one
line on stderr with exit 2."""

from __future__ import annotations

import importlib
import sys
import typing

import pytest
import typer
import typer.testing
from typer.testing import CliRunner

app_module = importlib.import_module("create_vc.cli.app")  # (create_vc.cli.app is also the Typer object)
runner = CliRunner()

#: Values for the required parameters, so the option under test is what decides the outcome.
REQUIRED = {"data": ["80"], "mission": ["m.yaml"], "log": ["run.log"], "mission_or_plan": ["m.yaml"],
            "out": ["--out", "o.yaml"]}
#: Values to try on every option that takes one (str, Literal, int, float, Path, enum, list).
VALUES = ["bogus", "", "1.5", "abc", "-3", "7", "a b", "1e400", "nan", "Paper", "CREATE1", "create1",
          "é\udcff", "--x"]


SEEN: list[dict[str, object]] = []


def _group_recording() -> typer.core.TyperGroup:
    """create-vc's command group with every command's body replaced by a recorder of its values."""
    group = typer.main.get_command(app_module.app)
    for command in group.commands.values():  # type: ignore[attr-defined]
        command.callback = lambda **values: SEEN.append(values)
    return group


GROUP = _group_recording()


def _cases() -> list[list[str]]:
    cases = []
    for name, command in GROUP.commands.items():  # type: ignore[attr-defined]
        required = [v for p in command.params if p.required for v in REQUIRED[p.name]]
        cases.append([name, *required])
        for p in command.params:
            if p.param_type_name != "option" or getattr(p, "is_flag", False):
                continue
            annotation = p.type_descriptor.annotation
            literal = typing.get_origin(annotation) is typing.Literal
            choices = list(typing.get_args(annotation)) if literal else []
            for value in [*map(str, choices), *VALUES]:
                cases.append([name, *required, p.opts[0], value])
    return cases


def _outcome(args: list[str], lean: bool, monkeypatch: pytest.MonkeyPatch) -> tuple[object, ...]:
    SEEN.clear()
    with monkeypatch.context() as patch:
        if not lean:
            patch.setattr(app_module, "_plain_value", lambda *_: None)  # typer's coercion for every value
        patch.setattr(typer.testing, "_get_command", lambda _: GROUP)  # the recording group
        result = runner.invoke(app_module.app, args)
    values = [{k: (type(v).__name__, repr(v)) for k, v in s.items()} for s in SEEN]
    return result.exit_code, result.stdout, result.stderr, values


CASES = _cases()


def test_every_option_is_covered() -> None:
    assert len(CASES) > 500  # 9 commands, about 50 options with values, 14+ values each


def test_values_and_errors_are_typers_own_on_every_command(monkeypatch: pytest.MonkeyPatch) -> None:
    accepted = refused = 0
    for args in CASES:
        lean = _outcome(args, True, monkeypatch)
        full = _outcome(args, False, monkeypatch)
        assert lean == full, args
        code, _, stderr, values = lean
        if code == 0:
            accepted += 1
            assert len(values) == 1, args
        else:
            refused += 1
            assert code == 2 and not values, (args, lean)
            assert stderr.count("\n") == 1 and stderr.startswith("create-vc"), (args, stderr)
    assert accepted > 100 and refused > 100  # both kinds exercised


def _main(args: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
          ) -> tuple[object, str, str]:
    """create-vc's console entry point run in this process: (exit code, stdout, stderr)."""
    import create_vc.cli

    monkeypatch.setattr(sys, "argv", ["create-vc", *args])
    capsys.readouterr()
    try:
        create_vc.cli.main()
        code: object = 0
    except SystemExit as end:
        code = end.code
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("args", [
    ["plan", "/nonexistent/m.yaml"],
    ["plan", "/nonexistent/m.yaml", "--cost", "paper", "--out", "/nonexistent/p.json"],
    ["plan", "missions/office.yaml", "--robot", "/nonexistent/r.yaml"],
    ["plan", "missions/office.yaml", "--cost", "Paper"],
    ["report", "/nonexistent/run.log"],
    ["run", "/nonexistent/m.yaml", "--sim"],
    ["upload", "/nonexistent/m.yaml", "--dry-run"],
    ["upload", "missions/office.yaml", "--dry-run", "--delay", "abc"],
    ["sim", "--seed", "x"],
    ["decode", "zz"],
    ["calibrate", "--sim", "--out", "o.yaml", "--runs", "1.5"],
])
def test_real_commands_refuse_bad_input_in_one_line_as_before(
    args: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The commands themselves (not recorders), through the console entry point: a missing file or a
    bad value is one line on stderr and exit 2, the same with and without the lean coercion."""
    lean = _main(args, capsys, monkeypatch)
    with monkeypatch.context() as patch:
        patch.setattr(app_module, "_plain_value", lambda *_: None)
        full = _main(args, capsys, monkeypatch)
    assert lean == full
    code, out, err = lean
    assert code == 2 and out == "", lean
    # (in-process under pytest, click names the program after pytest's __main__: only "create-vc" in it)
    assert err.count("\n") == 1 and err.endswith("\n") and "create-vc" in err, err
