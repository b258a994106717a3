"""Every OI opcode of both models: its data-byte count and the modes it acts in (docs/oi_notes.md §2.1)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import IntEnum
from types import MappingProxyType

from firmware_protocol.models import Mode, Model, as_model


class Opcode(IntEnum):
    """OI opcodes of Create 1 and Create 2; the first name of a value is canonical, later ones are aliases."""

    RESET = 7
    START = 128
    BAUD = 129
    CONTROL = 130
    SAFE = 131
    FULL = 132
    POWER = 133
    SPOT = 134
    CLEAN = 135
    DEMO_OR_MAX = 136
    DRIVE = 137
    LOW_SIDE_OR_MOTORS = 138
    LEDS = 139
    SONG = 140
    PLAY = 141
    SENSORS = 142
    SEEK_DOCK = 143
    PWM_LOW_SIDE_OR_MOTORS = 144
    DRIVE_DIRECT = 145
    DRIVE_PWM = 146
    DIGITAL_OUTPUTS = 147
    STREAM = 148
    QUERY_LIST = 149
    PAUSE_RESUME = 150
    SEND_IR = 151
    SCRIPT = 152
    PLAY_SCRIPT = 153
    SHOW_SCRIPT = 154
    WAIT_TIME = 155
    WAIT_DISTANCE = 156
    WAIT_ANGLE = 157
    WAIT_EVENT = 158
    SCHEDULING_LEDS = 162
    DIGIT_LEDS_RAW = 163
    DIGIT_LEDS_ASCII = 164
    BUTTONS = 165
    SCHEDULE = 167
    SET_DAY_TIME = 168
    STOP = 173
    # Model-specific aliases of the shared numbers (Create 1 name / Create 2 name).
    COVER = 135
    DEMO = 136
    MAX_CLEAN = 136
    LOW_SIDE_DRIVERS = 138
    MOTORS = 138
    COVER_AND_DOCK = 143
    PWM_LOW_SIDE_DRIVERS = 144
    PWM_MOTORS = 144


@dataclass(frozen=True)
class OpcodeSpec:
    """One model's view of an opcode: data bytes (None = variable), modes it acts in, and what it does.

    ``actuator`` is True for commands that change nothing in Passive (drive, LEDs, Play, ...): the
    firmware accepts their bytes there but ignores them.
    """

    opcode: int
    name: str
    data_bytes: int | None
    modes: frozenset[Mode]
    actuator: bool
    description: str


_ALWAYS = frozenset({Mode.OFF, Mode.PASSIVE, Mode.SAFE, Mode.FULL})
_PSF = frozenset({Mode.PASSIVE, Mode.SAFE, Mode.FULL})
_SF = frozenset({Mode.SAFE, Mode.FULL})

# (opcode, name, data bytes, modes, description); actuator is derived: modes == Safe/Full.
_Row = tuple[int, str, int | None, frozenset[Mode], str]

_COMMON: tuple[_Row, ...] = (
    (128, "Start", 0, _ALWAYS, "start the OI; mode becomes Passive"),
    (129, "Baud", 1, _PSF, "set the baud rate by code 0..11; wait 100 ms before sending at the new rate"),
    (130, "Control", 0, _PSF, "deprecated; same as Safe"),
    (131, "Safe", 0, _PSF, "Safe mode: full control with cliff, wheel-drop and charger checks"),
    (132, "Full", 0, _PSF, "Full mode: full control, safety checks off"),
    (137, "Drive", 4, _SF, "velocity mm/s and turn radius mm, both signed 16-bit"),
    (139, "LEDs", 3, _SF, "LED bits, power LED colour and intensity"),
    (140, "Song", None, _PSF, "define song: number, length n, then n (note, duration) pairs; 2+2n bytes"),
    (141, "Play", 1, _SF, "play a defined song"),
    (142, "Sensors", 1, _PSF, "request one packet or group; reply is its raw data bytes"),
    (145, "Drive Direct", 4, _SF, "right then left wheel velocity, mm/s, signed 16-bit"),
    (148, "Stream", None, _PSF, "start a 15 ms stream of n packets; 1+n bytes"),
    (149, "Query List", None, _PSF, "request n packets at once; 1+n bytes; reply unframed"),
    (150, "Pause/Resume Stream", 1, _PSF, "0 pauses the stream, 1 resumes it with the last list"),
)

_CREATE1_ONLY: tuple[_Row, ...] = (
    (134, "Spot", 0, _PSF, "Spot Cover demo; mode becomes Passive"),
    (135, "Cover", 0, _PSF, "Cover demo (demo 0); mode becomes Passive"),
    (136, "Demo", 1, _PSF, "run demo n (255 aborts); mode becomes Passive"),
    (138, "Low Side Drivers", 1, _SF, "switch low-side drivers LD0..LD2 fully on or off"),
    (143, "Cover and Dock", 0, _PSF, "Cover and Dock demo; mode becomes Passive"),
    (144, "PWM Low Side Drivers", 3, _SF, "duty 0..128 for LD2, LD1, LD0"),
    (147, "Digital Outputs", 1, _SF, "cargo-bay digital outputs 0..2"),
    (151, "Send IR", 1, _SF, "send a byte over an IR LED on low-side driver 1"),
    (152, "Script", None, _PSF, "store a script of up to 100 command bytes; 1+len bytes"),
    (153, "Play Script", 0, _PSF, "run the stored script"),
    (154, "Show Script", 0, _PSF, "reply with the stored script [len][bytes]; halts any stream"),
    (155, "Wait Time", 1, _PSF, "wait t tenths of a second, ignoring all input"),
    (156, "Wait Distance", 2, _PSF, "wait until the signed distance in mm is travelled"),
    (157, "Wait Angle", 2, _PSF, "wait until the signed angle in degrees (CCW +) is turned"),
    (158, "Wait Event", 1, _PSF, "wait for an event (signed; negative waits for its inverse)"),
)

_CREATE2_ONLY: tuple[_Row, ...] = (
    (7, "Reset", 0, _ALWAYS, "reset as if the battery were pulled; mode becomes Off; prints a banner"),
    (133, "Power", 0, _PSF, "power down; mode becomes Passive"),
    (134, "Spot", 0, _PSF, "spot clean; mode becomes Passive"),
    (135, "Clean", 0, _PSF, "default clean; mode becomes Passive"),
    (136, "Max", 0, _PSF, "max clean; mode becomes Passive"),
    (138, "Motors", 1, _SF, "side brush, vacuum and main brush on/off and direction"),
    (143, "Seek Dock", 0, _PSF, "seek the dock; mode becomes Passive"),
    (144, "PWM Motors", 3, _SF, "main brush, side brush (signed -127..127) and vacuum (0..127) duty"),
    (146, "Drive PWM", 4, _SF, "right then left wheel PWM, signed -255..255"),
    (162, "Scheduling LEDs", 2, _SF, "weekday LEDs and scheduling LEDs (560/570 only)"),
    (163, "Digit LEDs Raw", 4, _SF, "7-segment bits for the four digits (does not work on current firmware)"),
    (164, "Digit LEDs ASCII", 4, _SF, "ASCII 32..126 for the four digits, leftmost first"),
    (165, "Buttons", 1, _PSF, "press buttons (packet 18 layout); released after 1/6 s"),
    (167, "Schedule", 15, _PSF, "set the cleaning schedule: days, then hour and minute per day"),
    (168, "Set Day/Time", 3, _PSF, "set day (0 = Sunday), hour and minute"),
    (173, "Stop", 0, _PSF, "stop the OI; mode becomes Off, streams stop"),
)


def _build(rows: tuple[_Row, ...]) -> Mapping[int, OpcodeSpec]:
    specs = {
        op: OpcodeSpec(op, name, n, modes, modes == _SF, description)
        for op, name, n, modes, description in rows
    }
    return MappingProxyType(dict(sorted(specs.items())))


_TABLES: dict[Model, Mapping[int, OpcodeSpec]] = {
    Model.CREATE1: _build(_COMMON + _CREATE1_ONLY),
    Model.CREATE2: _build(_COMMON + _CREATE2_ONLY),
}


def opcode_table(model: Model | str) -> Mapping[int, OpcodeSpec]:
    """The opcodes one model understands, keyed by opcode number (read-only)."""
    return _TABLES[as_model(model)]


def opcode_spec(model: Model | str, opcode: int) -> OpcodeSpec:
    """One opcode's spec; ValueError naming the model if it lacks that opcode."""
    model = as_model(model)
    try:
        return _TABLES[model][opcode]
    except KeyError:
        raise ValueError(f"opcode {opcode} is not an OI command on {model.value}") from None


def command_data_length(model: Model | str, opcode: int, following: bytes) -> int | None:
    """Total data bytes a command needs, given the bytes seen after its opcode so far.

    None while the length is not yet known: Song before its length byte (the second data byte), Stream,
    Query List and Script before their first data byte. The length byte is taken as sent, whatever its
    value, because that is how many bytes the firmware will consume.
    """
    spec = opcode_spec(model, opcode)
    if spec.data_bytes is not None:
        return spec.data_bytes
    if opcode == Opcode.SONG:
        return 2 + 2 * following[1] if len(following) >= 2 else None
    # Stream, Query List, Script: [n][n bytes]
    return 1 + following[0] if len(following) >= 1 else None
