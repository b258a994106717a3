"""`create-vc decode`: show what OI bytes mean, as stream frames or as the reply to a Sensors request.

Byte tokens are hex, optionally 0x-prefixed: ``13``, ``0x13``, or a run such as ``13062b`` (an even
number of digits, two per byte). Decimal is not accepted, so ``19`` always means 0x19.
"""

from __future__ import annotations

import re

import typer

from create_vc.cli.app import app
from create_vc.errors import InputError
from firmware_protocol import Model

_TOKEN = re.compile(r"(?:0[xX])?([0-9a-fA-F]+)")


def parse_hex_tokens(tokens: list[str]) -> bytes:
    """Turn hex tokens into bytes; InputError naming the first bad token."""
    out = bytearray()
    for index, token in enumerate(tokens, start=1):
        match = _TOKEN.fullmatch(token.strip())
        digits = match.group(1) if match else ""
        if not match or (len(digits) > 2 and len(digits) % 2):
            raise InputError(
                f"byte {index} {token!r} is not hex; give bytes as hex like 13, 0x13 or 13062b "
                "(two digits per byte)"
            )
        out += bytes.fromhex(digits.zfill(2) if len(digits) <= 2 else digits)
    return bytes(out)


def _value_text(model: Model, packet_id: int, value: int) -> tuple[str, str]:
    """(value, unit) cells: the number, with the packet's meaning appended where it adds something."""
    from firmware_protocol import format_value, packet_spec

    spec = packet_spec(model, packet_id)
    unit = "°C" if spec.unit == "degC" else spec.unit
    shown = format_value(model, packet_id, value)
    plain = f"{value} {unit}" if unit else str(value)
    return (str(value) if shown == plain else f"{value} ({shown})"), unit


@app.command()
def decode(
    data: list[str] = typer.Argument(  # noqa: B008 - typer declares arguments this way
        ..., metavar="BYTES...", help="Bytes in hex, e.g. 13 06 2b 03 e8 2c fd e8 c0 (0x prefix optional)."
    ),
    model: Model = typer.Option(  # noqa: B008
        Model.CREATE2, "--model", help="Robot model whose packet tables apply."
    ),
    packet: int | None = typer.Option(  # noqa: B008
        None,
        "--packet",
        metavar="ID",
        help="Decode BYTES as the reply to Sensors (142) for this packet or group id.",
    ),
    headerless: bool = typer.Option(  # noqa: B008
        False,
        "--headerless-checksum",
        help="Also accept frames whose checksum leaves out the header (Create 1 document's example).",
    ),
) -> None:
    """Decode OI bytes: every valid stream frame in them, or one Sensors reply with --packet."""
    from rich.console import Console
    from rich.table import Table

    from firmware_protocol import StreamParser, decode_reply, is_valid_id, packet_table

    raw = parse_hex_tokens(data)
    console = Console()
    names = packet_table(model)

    if packet is not None:
        if not is_valid_id(model, packet):
            raise InputError(f"--packet {packet} is not a sensor packet or group on {model.value}")
        try:
            values = decode_reply(model, packet, raw)
        except ValueError as error:
            raise InputError(f"BYTES: {error}") from None
        table = Table(title=f"Sensors {packet} reply ({model.value})")
        for column in ("id", "name", "value", "unit"):
            table.add_column(column, justify="right" if column in ("id", "value") else "left")
        for pid, value in values.items():
            table.add_row(str(pid), names[pid].name, *_value_text(model, pid, value))
        console.print(table)
        return

    parser = StreamParser(model, accept_headerless_checksum=headerless)
    frames = parser.feed(raw) + parser.flush()  # the input is complete: judge pending candidates
    if frames:
        table = Table(title=f"Stream frames ({model.value})")
        for column in ("frame", "id", "name", "value", "unit"):
            table.add_column(column, justify="right" if column in ("frame", "id", "value") else "left")
        for number, frame in enumerate(frames, start=1):
            for pid, value in frame.values.items():
                table.add_row(str(number), str(pid), names[pid].name, *_value_text(model, pid, value))
        console.print(table)
    else:
        console.print("no valid stream frame found")
    s = parser.stats
    console.print(
        f"frames {s.frames}; dropped {s.bytes_skipped} byte(s); rejected candidates: {s.bad_checksums} "
        f"bad checksum, {s.unknown_ids} unknown id, {s.bad_lengths} bad length, {s.truncated} truncated; "
        f"{parser.buffered} byte(s) incomplete at the end",
        highlight=False,
        soft_wrap=True,
    )
