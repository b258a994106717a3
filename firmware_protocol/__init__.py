"""The iRobot Open Interface (Create 1 OI v2, Create 2 / Roomba 600 OI) as data and a pure codec.

No I/O and no clocks: tables of opcodes and sensor packets per model, command encoders, packet
decoders, a command splitter (for the simulated firmware) and a resynchronising stream-frame parser.

Names are loaded on first use (PEP 562 module ``__getattr__``): ``from firmware_protocol import Model``
imports firmware_protocol.models alone, so ``create-vc plan`` does not pay for the sensor, stream and
command tables it never uses (about 0.1 s at start-up, issue 17). Every public name works as before.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the same names, for type checkers; at run time __getattr__ loads them
    from firmware_protocol import commands
    from firmware_protocol.annotate import annotate, describe
    from firmware_protocol.command_parser import Command, CommandParser, UnknownOpcode
    from firmware_protocol.commands import (
        RADIUS_SPIN_CCW,
        RADIUS_SPIN_CW,
        RADIUS_STRAIGHT,
        RADIUS_STRAIGHT_ALT,
        WaitEvent,
    )
    from firmware_protocol.models import (
        BAUD_CODES,
        DEFAULT_BAUD,
        Mode,
        Model,
        as_model,
        baud_code,
        geometry,
    )
    from firmware_protocol.opcodes import Opcode, OpcodeSpec, command_data_length, opcode_spec, opcode_table
    from firmware_protocol.packets import (
        PacketId,
        PacketSpec,
        expand,
        group_table,
        is_valid_id,
        packet_spec,
        packet_table,
        reply_size,
    )
    from firmware_protocol.robot_spec import RobotSpec, robot_spec
    from firmware_protocol.sensors import (
        BumpsWheelDrops,
        ChargingSources,
        ChargingState,
        Create1Buttons,
        Create2Buttons,
        LightBumper,
        Overcurrents,
        buttons_from_raw,
        decode_packet,
        decode_query,
        decode_reply,
        encode_packet,
        encode_query,
        encode_reply,
        encoder_delta,
        format_value,
        to_signed16,
    )
    from firmware_protocol.stream import (
        HEADER,
        ParserStats,
        StreamFrame,
        StreamParser,
        checksum,
        encode_frame,
        encode_frame_from,
        frame_size,
    )

#: Each public name and the submodule that defines it.
_HOME: dict[str, str] = {
    "annotate": "annotate",
    "describe": "annotate",
    "Command": "command_parser",
    "CommandParser": "command_parser",
    "UnknownOpcode": "command_parser",
    "RADIUS_SPIN_CCW": "commands",
    "RADIUS_SPIN_CW": "commands",
    "RADIUS_STRAIGHT": "commands",
    "RADIUS_STRAIGHT_ALT": "commands",
    "WaitEvent": "commands",
    "BAUD_CODES": "models",
    "DEFAULT_BAUD": "models",
    "Mode": "models",
    "Model": "models",
    "as_model": "models",
    "baud_code": "models",
    "geometry": "models",
    "Opcode": "opcodes",
    "OpcodeSpec": "opcodes",
    "command_data_length": "opcodes",
    "opcode_spec": "opcodes",
    "opcode_table": "opcodes",
    "PacketId": "packets",
    "PacketSpec": "packets",
    "expand": "packets",
    "group_table": "packets",
    "is_valid_id": "packets",
    "packet_spec": "packets",
    "packet_table": "packets",
    "reply_size": "packets",
    "RobotSpec": "robot_spec",
    "robot_spec": "robot_spec",
    "BumpsWheelDrops": "sensors",
    "ChargingSources": "sensors",
    "ChargingState": "sensors",
    "Create1Buttons": "sensors",
    "Create2Buttons": "sensors",
    "LightBumper": "sensors",
    "Overcurrents": "sensors",
    "buttons_from_raw": "sensors",
    "decode_packet": "sensors",
    "decode_query": "sensors",
    "decode_reply": "sensors",
    "encode_packet": "sensors",
    "encode_query": "sensors",
    "encode_reply": "sensors",
    "encoder_delta": "sensors",
    "format_value": "sensors",
    "to_signed16": "sensors",
    "HEADER": "stream",
    "ParserStats": "stream",
    "StreamFrame": "stream",
    "StreamParser": "stream",
    "checksum": "stream",
    "encode_frame": "stream",
    "encode_frame_from": "stream",
    "frame_size": "stream",
}

__all__ = [
    "BAUD_CODES",
    "DEFAULT_BAUD",
    "HEADER",
    "RADIUS_SPIN_CCW",
    "RADIUS_SPIN_CW",
    "RADIUS_STRAIGHT",
    "RADIUS_STRAIGHT_ALT",
    "BumpsWheelDrops",
    "ChargingSources",
    "ChargingState",
    "Command",
    "CommandParser",
    "Create1Buttons",
    "Create2Buttons",
    "LightBumper",
    "Mode",
    "Model",
    "RobotSpec",
    "robot_spec",
    "Opcode",
    "OpcodeSpec",
    "Overcurrents",
    "PacketId",
    "PacketSpec",
    "ParserStats",
    "StreamFrame",
    "StreamParser",
    "UnknownOpcode",
    "WaitEvent",
    "annotate",
    "as_model",
    "baud_code",
    "buttons_from_raw",
    "checksum",
    "command_data_length",
    "commands",
    "decode_packet",
    "decode_query",
    "decode_reply",
    "describe",
    "encode_frame",
    "encode_frame_from",
    "encode_packet",
    "encode_query",
    "encode_reply",
    "encoder_delta",
    "expand",
    "format_value",
    "frame_size",
    "geometry",
    "group_table",
    "is_valid_id",
    "opcode_spec",
    "opcode_table",
    "packet_spec",
    "packet_table",
    "reply_size",
    "to_signed16",
]


def __getattr__(name: str) -> Any:
    """Load a public name (or the ``commands`` submodule) from its submodule on first use."""
    if name == "commands":
        return importlib.import_module("firmware_protocol.commands")
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module 'firmware_protocol' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"firmware_protocol.{home}"), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """The package module, which keeps ``annotate`` and ``robot_spec`` the functions of those names.

    Importing a submodule binds it on its package under its own name; two submodules share their
    name with the function they define, and before lazy loading the function was bound last. So the
    import system's binding of those submodules is ignored here, and __getattr__ gives the function.
    """

    def __setattr__(self, name: str, value: object) -> None:
        if name in _HOME and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
