"""`create-vc decode` end to end: the README's first command, Sensors replies and bad input."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from create_vc.cli import app
from create_vc.cli.decode import parse_hex_tokens
from create_vc.errors import InputError

runner = CliRunner()


def _rows(output: str) -> dict[str, list[str]]:
    """Table rows keyed by the name column (cells split on the box-drawing bar)."""
    rows = {}
    for line in output.splitlines():
        cells = [cell.strip() for cell in line.split("│")[1:-1]]
        if len(cells) >= 4:
            rows[cells[-3]] = cells
    return rows


def test_readme_first_command() -> None:
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "create_vc",
            "decode",
            "--model",
            "create2",
            *"13 06 2b 03 e8 2c fd e8 c0".split(),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    rows = _rows(result.stdout)
    assert rows["left encoder"][-2:] == ["1000", "counts"]
    assert rows["right encoder"][-2:] == ["-536", "counts"]
    assert "frames 1; dropped 0 byte(s)" in result.stdout


def test_stream_with_garbage_reports_drops() -> None:
    result = runner.invoke(app, ["decode", "--model", "create1", "ff", "0x13", "13", "08", "07", "01", "1300",
                                 "0f", "14", "fffe", "aa"])  # fmt: skip
    assert result.exit_code == 0, result.output
    rows = _rows(result.output)
    assert rows["bumps and wheel drops"][-2] == "1 (bump right)"
    assert rows["distance"][-2:] == ["15", "mm"] and rows["angle"][-2:] == ["-2", "deg"]
    assert re.search(r"frames 1; dropped 2 byte\(s\)", result.output)


def test_packet_reply() -> None:
    result = runner.invoke(app, ["decode", "--model", "create2", "--packet", "107", *["00"] * 8, "01"])
    assert result.exit_code == 0, result.output
    rows = _rows(result.output)
    assert rows["left motor current"][-2:] == ["0", "mA"] and rows["stasis"][-2] == "1 (toggling)"


def test_headerless_checksum_option() -> None:
    doc = "13 05 1d 02 19 0d 00 b6".split()
    assert "no valid stream frame" in runner.invoke(app, ["decode", "--model", "create1", *doc]).output
    result = runner.invoke(app, ["decode", "--model", "create1", "--headerless-checksum", *doc])
    assert _rows(result.output)["cliff front left signal"][-2] == "537"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["decode", "13", "zz"], "byte 2 'zz' is not hex"),
        (["decode", "130"], "byte 1 '130' is not hex"),
        (["decode", "--packet", "99", "00"], "--packet 99 is not a sensor packet or group on create2"),
        (["decode", "--model", "create1", "--packet", "43", "00", "00"], "on create1"),
        (["decode", "--packet", "7", "00", "00"], "is 1 byte(s), got 2"),
    ],
)
def test_bad_input_is_one_line_exit_2(args: list[str], message: str) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "create_vc", *args], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2
    assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert "Traceback" not in result.stderr


def test_parse_hex_tokens() -> None:
    assert parse_hex_tokens(["13", "0x06", "2B", "03e8", "f"]) == bytes([0x13, 6, 0x2B, 3, 0xE8, 0x0F])
    for bad in (["0x"], ["-1"], ["12 3"], ["abc"]):
        with pytest.raises(InputError):
            parse_hex_tokens(bad)
