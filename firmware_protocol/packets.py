"""Every sensor packet and group of both models: size, signedness, unit and range (docs/oi_notes.md §3).

Where the specs disagree the table makes one choice, noted at the row:
- 14 on Create 2: 0..29 (bits 0, 2, 3, 4; bit 1 reserved), the table's range, not the text's 0..31.
- 21 on Create 2: 0..6 (the membership table), one more than the listed states, so a simulator may
  report an undocumented state.
- 36 on Create 2: 0..4, the same song numbers the Song command accepts (libcreate's 0..4).
- 38 on Create 1: 0..43 (the text), not the quick reference's 0..42.
- 43/44: signed, as the C2 spec, PyRoombaAdapter and YARC decode them (pycreate2 and libcreate read
  them unsigned); a driver differencing counts must wrap mod 2**16 either way.
- 54..57: signed (the C2 table's label and range), despite its text saying unsigned.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import IntEnum
from types import MappingProxyType

from firmware_protocol.models import Model, as_model


class PacketId(IntEnum):
    """Sensor packet ids 7..58 (43..58 exist on Create 2 only) and the group ids."""

    GROUP_0 = 0
    GROUP_1 = 1
    GROUP_2 = 2
    GROUP_3 = 3
    GROUP_4 = 4
    GROUP_5 = 5
    GROUP_6 = 6
    BUMPS_WHEEL_DROPS = 7
    WALL = 8
    CLIFF_LEFT = 9
    CLIFF_FRONT_LEFT = 10
    CLIFF_FRONT_RIGHT = 11
    CLIFF_RIGHT = 12
    VIRTUAL_WALL = 13
    OVERCURRENTS = 14
    DIRT_DETECT = 15
    UNUSED_16 = 16
    IR_OMNI = 17
    BUTTONS = 18
    DISTANCE = 19
    ANGLE = 20
    CHARGING_STATE = 21
    VOLTAGE = 22
    CURRENT = 23
    TEMPERATURE = 24
    BATTERY_CHARGE = 25
    BATTERY_CAPACITY = 26
    WALL_SIGNAL = 27
    CLIFF_LEFT_SIGNAL = 28
    CLIFF_FRONT_LEFT_SIGNAL = 29
    CLIFF_FRONT_RIGHT_SIGNAL = 30
    CLIFF_RIGHT_SIGNAL = 31
    CARGO_BAY_DIGITAL_INPUTS = 32
    CARGO_BAY_ANALOG = 33
    CHARGING_SOURCES = 34
    OI_MODE = 35
    SONG_NUMBER = 36
    SONG_PLAYING = 37
    STREAM_PACKETS = 38
    REQUESTED_VELOCITY = 39
    REQUESTED_RADIUS = 40
    REQUESTED_RIGHT_VELOCITY = 41
    REQUESTED_LEFT_VELOCITY = 42
    LEFT_ENCODER = 43
    RIGHT_ENCODER = 44
    LIGHT_BUMPER = 45
    LIGHT_BUMP_LEFT_SIGNAL = 46
    LIGHT_BUMP_FRONT_LEFT_SIGNAL = 47
    LIGHT_BUMP_CENTER_LEFT_SIGNAL = 48
    LIGHT_BUMP_CENTER_RIGHT_SIGNAL = 49
    LIGHT_BUMP_FRONT_RIGHT_SIGNAL = 50
    LIGHT_BUMP_RIGHT_SIGNAL = 51
    IR_LEFT = 52
    IR_RIGHT = 53
    LEFT_MOTOR_CURRENT = 54
    RIGHT_MOTOR_CURRENT = 55
    MAIN_BRUSH_CURRENT = 56
    SIDE_BRUSH_CURRENT = 57
    STASIS = 58
    GROUP_100 = 100
    GROUP_101 = 101
    GROUP_106 = 106
    GROUP_107 = 107


@dataclass(frozen=True)
class PacketSpec:
    """One sensor packet on one model: big-endian, ``size`` bytes, two's complement when ``signed``."""

    id: int
    name: str
    size: int
    signed: bool
    unit: str
    minimum: int
    maximum: int
    description: str


_S16 = (-32768, 32767)
_U16 = (0, 65535)

# (id, name, size, signed, unit, (min, max), description)
_Row = tuple[int, str, int, bool, str, tuple[int, int], str]


def _common_rows(model: Model) -> list[_Row]:
    c1 = model is Model.CREATE1
    return [
        (
            7,
            "bumps and wheel drops",
            1,
            False,
            "bits",
            (0, 31) if c1 else (0, 15),
            "bit0 bump right, bit1 bump left, bit2 drop right, bit3 drop left"
            + (", bit4 caster drop" if c1 else ""),
        ),
        (
            8,
            "wall",
            1,
            False,
            "bool",
            (0, 1),
            "wall seen" + ("" if c1 else " (deprecated: light bumper right)"),
        ),
        (9, "cliff left", 1, False, "bool", (0, 1), "cliff seen"),
        (10, "cliff front left", 1, False, "bool", (0, 1), "cliff seen"),
        (11, "cliff front right", 1, False, "bool", (0, 1), "cliff seen"),
        (12, "cliff right", 1, False, "bool", (0, 1), "cliff seen"),
        (13, "virtual wall", 1, False, "bool", (0, 1), "virtual wall (or Home Base force field) seen"),
        (
            14,
            "overcurrents",
            1,
            False,
            "bits",
            (0, 31) if c1 else (0, 29),
            "bit0 LD1, bit1 LD0, bit2 LD2, bit3 right wheel, bit4 left wheel"
            if c1
            else "bit0 side brush, bit2 main brush, bit3 right wheel, bit4 left wheel",
        ),
        (15, "unused 15", 1, False, "", (0, 0), "always 0")
        if c1
        else (15, "dirt detect", 1, False, "", (0, 255), "dirt level"),
        (16, "unused 16", 1, False, "", (0, 0), "always 0"),
        (
            17,
            "IR omni",
            1,
            False,
            "",
            (0, 255),
            "IR character received by the omni receiver; " + ("255 = none" if c1 else "0 = none"),
        ),
        (
            18,
            "buttons",
            1,
            False,
            "bits",
            (0, 5) if c1 else (0, 255),
            "bit0 Play, bit2 Advance"
            if c1
            else "bit0 Clean, bit1 Spot, bit2 Dock, bit3 Minute, bit4 Hour, bit5 Day, bit6 Schedule, "
            "bit7 Clock",
        ),
        (
            19,
            "distance",
            2,
            True,
            "mm",
            _S16,
            "mean wheel travel since the last read; saturates"
            + ("" if c1 else " (wrong before firmware 3.3.0)"),
        ),
        (
            20,
            "angle",
            2,
            True,
            "deg",
            _S16,
            "rotation since the last read, CCW positive; saturates"
            + ("" if c1 else " (firmware <= 3.4.0: divide by 0.324056)"),
        ),
        (
            21,
            "charging state",
            1,
            False,
            "",
            (0, 5) if c1 else (0, 6),
            "0 not charging, 1 reconditioning, 2 full, 3 trickle, 4 waiting, 5 fault",
        ),
        (22, "voltage", 2, False, "mV", _U16, "battery voltage"),
        (23, "current", 2, True, "mA", _S16, "battery current; negative while discharging"),
        (24, "temperature", 1, True, "degC", (-128, 127), "battery temperature"),
        (25, "battery charge", 2, False, "mAh", _U16, "charge left in the battery"),
        (26, "battery capacity", 2, False, "mAh", _U16, "estimated battery capacity"),
        (
            27,
            "wall signal",
            2,
            False,
            "",
            (0, 4095) if c1 else (0, 1023),
            "wall sensor strength" + ("" if c1 else " (deprecated)"),
        ),
        (28, "cliff left signal", 2, False, "", (0, 4095), "cliff sensor strength"),
        (29, "cliff front left signal", 2, False, "", (0, 4095), "cliff sensor strength"),
        (30, "cliff front right signal", 2, False, "", (0, 4095), "cliff sensor strength"),
        (31, "cliff right signal", 2, False, "", (0, 4095), "cliff sensor strength"),
        (
            32,
            "cargo bay digital inputs",
            1,
            False,
            "bits",
            (0, 31),
            "bit0..3 digital inputs 0..3, bit4 device detect / baud rate change (active low)",
        )
        if c1
        else (32, "unused 32", 1, False, "", (0, 0), "always 0"),
        (33, "cargo bay analog", 2, False, "", (0, 1023), "10-bit analog input, 0..5 V")
        if c1
        else (33, "unused 33", 2, False, "", (0, 0), "always 0"),
        (34, "charging sources", 1, False, "bits", (0, 3), "bit0 internal charger, bit1 home base"),
        (35, "OI mode", 1, False, "", (0, 3), "0 Off, 1 Passive, 2 Safe, 3 Full"),
        (
            36,
            "song number",
            1,
            False,
            "",
            (0, 15) if c1 else (0, 4),
            "number of the song playing or last played",
        ),
        (37, "song playing", 1, False, "bool", (0, 1), "a song is playing"),
        (38, "stream packets", 1, False, "", (0, 43) if c1 else (0, 108), "number of packets in the stream"),
        (39, "requested velocity", 2, True, "mm/s", (-500, 500), "velocity of the last Drive command"),
        (40, "requested radius", 2, True, "mm", _S16, "radius of the last Drive command"),
        (
            41,
            "requested right velocity",
            2,
            True,
            "mm/s",
            (-500, 500),
            "right wheel of the last Drive Direct",
        ),
        (42, "requested left velocity", 2, True, "mm/s", (-500, 500), "left wheel of the last Drive Direct"),
    ]


def _create2_rows() -> list[_Row]:
    light = ("left", "front left", "center left", "center right", "front right", "right")
    rows: list[_Row] = [
        (43, "left encoder", 2, True, "counts", _S16, "cumulative left wheel counts; rolls over"),
        (44, "right encoder", 2, True, "counts", _S16, "cumulative right wheel counts; rolls over"),
        (
            45,
            "light bumper",
            1,
            False,
            "bits",
            (0, 127),
            "bit0 left, bit1 front left, bit2 center left, bit3 center right, bit4 front right, bit5 right",
        ),
    ]
    rows += [
        (46 + i, f"light bump {side} signal", 2, False, "", (0, 4095), "light bump sensor strength")
        for i, side in enumerate(light)
    ]
    rows += [
        (52, "IR left", 1, False, "", (0, 255), "IR character received by the left receiver; 0 = none"),
        (53, "IR right", 1, False, "", (0, 255), "IR character received by the right receiver; 0 = none"),
        (54, "left motor current", 2, True, "mA", _S16, "left wheel motor current"),
        (55, "right motor current", 2, True, "mA", _S16, "right wheel motor current"),
        (56, "main brush current", 2, True, "mA", _S16, "main brush motor current"),
        (57, "side brush current", 2, True, "mA", _S16, "side brush motor current"),
        (58, "stasis", 1, False, "bits", (0, 3), "bit0 stasis toggling (forward progress), bit1 disabled"),
    ]
    return rows


def _build(rows: list[_Row]) -> Mapping[int, PacketSpec]:
    return MappingProxyType(
        {
            pid: PacketSpec(pid, name, size, signed, unit, lo, hi, desc)
            for pid, name, size, signed, unit, (lo, hi), desc in rows
        }
    )


_PACKETS: dict[Model, Mapping[int, PacketSpec]] = {
    Model.CREATE1: _build(_common_rows(Model.CREATE1)),
    Model.CREATE2: _build(_common_rows(Model.CREATE2) + _create2_rows()),
}

_COMMON_GROUPS: dict[int, tuple[int, ...]] = {
    0: tuple(range(7, 27)),
    1: tuple(range(7, 17)),
    2: tuple(range(17, 21)),
    3: tuple(range(21, 27)),
    4: tuple(range(27, 35)),
    5: tuple(range(35, 43)),
    6: tuple(range(7, 43)),
}

_GROUPS: dict[Model, Mapping[int, tuple[int, ...]]] = {
    Model.CREATE1: MappingProxyType(dict(_COMMON_GROUPS)),
    Model.CREATE2: MappingProxyType(
        {
            **_COMMON_GROUPS,
            100: tuple(range(7, 59)),
            101: tuple(range(43, 59)),
            106: tuple(range(46, 52)),
            107: tuple(range(54, 59)),
        }
    ),
}

_SIZES: dict[Model, dict[int, int]] = {
    model: {
        **{pid: spec.size for pid, spec in _PACKETS[model].items()},
        **{gid: sum(_PACKETS[model][m].size for m in members) for gid, members in _GROUPS[model].items()},
    }
    for model in Model
}

#: Reply size of every valid id (packet or group) per model, indexed by id; 0 = not a valid id.
#: A flat 256-entry table so the stream parser's hot path is one index per id.
SIZE_TABLE: dict[Model, tuple[int, ...]] = {
    model: tuple(_SIZES[model].get(i, 0) for i in range(256)) for model in Model
}


def packet_table(model: Model | str) -> Mapping[int, PacketSpec]:
    """The single packets (not groups) of one model, keyed by id (read-only)."""
    return _PACKETS[as_model(model)]


def group_table(model: Model | str) -> Mapping[int, tuple[int, ...]]:
    """One model's group packets: group id -> member ids in reply order (read-only)."""
    return _GROUPS[as_model(model)]


def is_valid_id(model: Model | str, packet_id: int) -> bool:
    """True if the id is a packet or group this model answers."""
    return packet_id in _SIZES[as_model(model)]


def reply_size(model: Model | str, packet_id: int) -> int:
    """Bytes in the reply to a packet or group id; ValueError for an id the model lacks."""
    model = as_model(model)
    try:
        return _SIZES[model][packet_id]
    except (KeyError, TypeError):
        raise ValueError(
            f"packet id {packet_id!r} is not a sensor packet or group on {model.value}"
        ) from None


def expand(model: Model | str, packet_id: int) -> tuple[int, ...]:
    """A group's member ids, or ``(packet_id,)`` for a single packet; ValueError for an unknown id."""
    model = as_model(model)
    reply_size(model, packet_id)
    return _GROUPS[model].get(packet_id, (packet_id,))


def packet_spec(model: Model | str, packet_id: int) -> PacketSpec:
    """One single packet's spec; ValueError for a group or an id the model lacks."""
    model = as_model(model)
    try:
        return _PACKETS[model][packet_id]
    except (KeyError, TypeError):
        raise ValueError(f"packet id {packet_id!r} is not a single sensor packet on {model.value}") from None
