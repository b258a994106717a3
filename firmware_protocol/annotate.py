"""Human-readable descriptions of command bytes, e.g. to print an uploaded Create 1 script."""

from __future__ import annotations

from firmware_protocol.command_parser import Command, CommandParser, UnknownOpcode
from firmware_protocol.models import BAUD_CODES, Model, as_model
from firmware_protocol.opcodes import Opcode, opcode_table
from firmware_protocol.packets import group_table, packet_table


def _s16(data: bytes, at: int) -> int:
    return int.from_bytes(data[at : at + 2], "big", signed=True)


def _packet_name(model: Model, pid: int) -> str:
    if pid in packet_table(model):
        return f"{pid} {packet_table(model)[pid].name}"
    if pid in group_table(model):
        return f"group {pid}"
    return f"{pid} (unknown)"


def _radius_text(radius: int) -> str:
    if radius in (-32768, 32767):
        return "straight"
    if radius == -1:
        return "spin clockwise"
    if radius == 1:
        return "spin counter-clockwise"
    return f"{radius} mm"


def describe(model: Model | str, command: Command) -> str:
    """One command as a short phrase: the opcode's name and its arguments with units."""
    model = as_model(model)
    spec = opcode_table(model)[command.opcode]
    op, d = command.opcode, command.data
    if op in (Opcode.DRIVE,):
        return f"Drive {_s16(d, 0)} mm/s, radius {_radius_text(_s16(d, 2))}"
    if op == Opcode.DRIVE_DIRECT:
        return f"Drive Direct right {_s16(d, 0)} mm/s, left {_s16(d, 2)} mm/s"
    if op == Opcode.DRIVE_PWM:
        return f"Drive PWM right {_s16(d, 0)}, left {_s16(d, 2)}"
    if op == Opcode.BAUD:
        return f"Baud {BAUD_CODES.get(d[0], f'code {d[0]} (invalid)')}"
    if op == Opcode.WAIT_TIME:
        return f"Wait Time {d[0] / 10:g} s"
    if op == Opcode.WAIT_DISTANCE:
        return f"Wait Distance {_s16(d, 0)} mm"
    if op == Opcode.WAIT_ANGLE:
        return f"Wait Angle {_s16(d, 0)} deg"
    if op == Opcode.WAIT_EVENT:
        event = d[0] - 256 if d[0] > 127 else d[0]
        return f"Wait Event {'not ' if event < 0 else ''}{abs(event)}"
    if op == Opcode.SENSORS:
        return f"Sensors {_packet_name(model, d[0])}"
    if op in (Opcode.STREAM, Opcode.QUERY_LIST):
        ids = ", ".join(_packet_name(model, pid) for pid in d[1:])
        return f"{spec.name} [{ids}]" if d[0] else f"{spec.name} (none)"
    if op == Opcode.PAUSE_RESUME:
        return "Resume Stream" if d[0] else "Pause Stream"
    if op == Opcode.SONG:
        return f"Song {d[0]}: {d[1]} note(s)"
    if op == Opcode.PLAY:
        return f"Play song {d[0]}"
    if op == Opcode.LEDS:
        return f"LEDs bits {d[0]:#04x}, power colour {d[1]}, intensity {d[2]}"
    if op == Opcode.SCRIPT:
        inner = "; ".join(text for _, text in annotate(model, d[1:]))
        return f"Script {d[0]} byte(s): {inner}" if d[0] else "Script (clear)"
    if op == Opcode.DEMO_OR_MAX and model is Model.CREATE1:
        return "Demo abort" if d[0] == 255 else f"Demo {d[0]}"
    if d:
        return f"{spec.name} " + " ".join(str(b) for b in d)
    return spec.name


def annotate(model: Model | str, data: bytes) -> list[tuple[bytes, str]]:
    """Split command bytes into ``(raw command, description)``; unknown and incomplete bytes say so."""
    model = as_model(model)
    parser = CommandParser(model)
    out: list[tuple[bytes, str]] = []
    for item in parser.feed(bytes(data)):
        if isinstance(item, UnknownOpcode):
            out.append((bytes([item.byte]), f"unknown opcode {item.byte}"))
        else:
            out.append((item.raw, describe(model, item)))
    if parser.pending:
        name = opcode_table(model)[parser.pending[0]].name
        out.append((parser.pending, f"incomplete {name}"))
    return out


__all__ = ["annotate", "describe"]
