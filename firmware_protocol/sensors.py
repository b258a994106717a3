"""Sensor packet codec: raw bytes <-> integers per model, typed views of bit packets, human formatting."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from enum import IntEnum

from firmware_protocol.models import Mode, Model, as_model
from firmware_protocol.packets import expand, packet_spec, reply_size


def decode_packet(model: Model | str, packet_id: int, data: bytes) -> int:
    """Decode one single packet's data bytes (big-endian, signedness applied); ValueError on wrong length."""
    spec = packet_spec(model, packet_id)
    if len(data) != spec.size:
        raise ValueError(f"packet {packet_id} ({spec.name}) takes {spec.size} byte(s), got {len(data)}")
    return int.from_bytes(data, "big", signed=spec.signed)


def encode_packet(model: Model | str, packet_id: int, value: int, *, strict: bool = True) -> bytes:
    """Encode one packet's value as the firmware sends it.

    ValueError if the value does not fit the packet's size and signedness; with ``strict`` (the default)
    also if it lies outside the spec's documented range. A simulator saturates before encoding.
    """
    spec = packet_spec(model, packet_id)
    bits = 8 * spec.size
    lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if spec.signed else (0, (1 << bits) - 1)
    if strict:
        lo, hi = spec.minimum, spec.maximum
    if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= hi:
        raise ValueError(f"packet {packet_id} ({spec.name}) value must be in {lo}..{hi}, got {value!r}")
    return value.to_bytes(spec.size, "big", signed=spec.signed)


def _decode_members(model: Model, ids: Iterable[int], data: bytes) -> dict[int, int]:
    values: dict[int, int] = {}
    offset = 0
    for pid in ids:
        spec = packet_spec(model, pid)
        values[pid] = int.from_bytes(data[offset : offset + spec.size], "big", signed=spec.signed)
        offset += spec.size
    return values


def decode_reply(model: Model | str, packet_id: int, data: bytes) -> dict[int, int]:
    """Decode a Sensors (142) reply for a packet or group: member id -> value, in id order."""
    model = as_model(model)
    size = reply_size(model, packet_id)
    if len(data) != size:
        raise ValueError(
            f"a reply to Sensors {packet_id} on {model.value} is {size} byte(s), got {len(data)}"
        )
    return _decode_members(model, expand(model, packet_id), data)


def encode_reply(
    model: Model | str, packet_id: int, values: Mapping[int, int], *, strict: bool = True
) -> bytes:
    """Encode the reply to Sensors ``packet_id``; ``values`` must hold every member; ValueError otherwise."""
    model = as_model(model)
    out = bytearray()
    for pid in expand(model, packet_id):
        if pid not in values:
            raise ValueError(f"a reply to Sensors {packet_id} needs a value for packet {pid}")
        out += encode_packet(model, pid, values[pid], strict=strict)
    return bytes(out)


def decode_query(model: Model | str, ids: Iterable[int], data: bytes) -> dict[int, int]:
    """Decode a Query List (149) reply: each asked id's data back to back, groups expanded to members."""
    model = as_model(model)
    ids = list(ids)
    size = sum(reply_size(model, pid) for pid in ids)
    if len(data) != size:
        raise ValueError(
            f"a Query List reply for ids {ids} on {model.value} is {size} byte(s), got {len(data)}"
        )
    members = [member for pid in ids for member in expand(model, pid)]
    return _decode_members(model, members, data)


def encode_query(
    model: Model | str, ids: Iterable[int], values: Mapping[int, int], *, strict: bool = True
) -> bytes:
    """Encode the reply to Query List (149) for ``ids`` (groups allowed), values taken from ``values``."""
    model = as_model(model)
    return b"".join(encode_reply(model, pid, values, strict=strict) for pid in ids)


def to_signed16(value: int) -> int:
    """Wrap any integer into the signed 16-bit range, as the firmware's rolling counters do."""
    return ((value + 0x8000) & 0xFFFF) - 0x8000


def encoder_delta(new: int, previous: int) -> int:
    """Counts moved between two encoder readings, correct across rollover (signed or unsigned readings)."""
    return to_signed16(new - previous)


# ---------------------------------------------------------------------------------------------------
# Typed views of bit packets


@dataclass(frozen=True)
class BumpsWheelDrops:
    """Packet 7. ``drop_caster`` exists on Create 1 only (bit 4) and is always False on Create 2."""

    bump_right: bool
    bump_left: bool
    drop_right: bool
    drop_left: bool
    drop_caster: bool = False

    @classmethod
    def from_raw(cls, raw: int) -> BumpsWheelDrops:
        return cls(*(bool(raw >> bit & 1) for bit in range(5)))

    @property
    def raw(self) -> int:
        flags = (self.bump_right, self.bump_left, self.drop_right, self.drop_left, self.drop_caster)
        return sum(1 << bit for bit, flag in enumerate(flags) if flag)

    @property
    def any_bump(self) -> bool:
        return self.bump_left or self.bump_right

    @property
    def any_drop(self) -> bool:
        return self.drop_left or self.drop_right or self.drop_caster


@dataclass(frozen=True)
class Overcurrents:
    """Packet 14. Wheels on both models; low-side drivers on Create 1, brushes on Create 2."""

    left_wheel: bool
    right_wheel: bool
    ld0: bool = False
    ld1: bool = False
    ld2: bool = False
    main_brush: bool = False
    side_brush: bool = False

    @classmethod
    def from_raw(cls, model: Model | str, raw: int) -> Overcurrents:
        bit = [bool(raw >> i & 1) for i in range(5)]
        if as_model(model) is Model.CREATE1:
            return cls(left_wheel=bit[4], right_wheel=bit[3], ld0=bit[1], ld1=bit[0], ld2=bit[2])
        return cls(left_wheel=bit[4], right_wheel=bit[3], main_brush=bit[2], side_brush=bit[0])


@dataclass(frozen=True)
class Create1Buttons:
    """Packet 18 on Create 1."""

    play: bool
    advance: bool

    @classmethod
    def from_raw(cls, raw: int) -> Create1Buttons:
        return cls(play=bool(raw & 1), advance=bool(raw & 4))


@dataclass(frozen=True)
class Create2Buttons:
    """Packet 18 on Create 2 (also the layout of the Buttons command, 165)."""

    clean: bool
    spot: bool
    dock: bool
    minute: bool
    hour: bool
    day: bool
    schedule: bool
    clock: bool

    @classmethod
    def from_raw(cls, raw: int) -> Create2Buttons:
        return cls(*(bool(raw >> bit & 1) for bit in range(8)))


def buttons_from_raw(model: Model | str, raw: int) -> Create1Buttons | Create2Buttons:
    """Packet 18 as the model's button view."""
    if as_model(model) is Model.CREATE1:
        return Create1Buttons.from_raw(raw)
    return Create2Buttons.from_raw(raw)


@dataclass(frozen=True)
class ChargingSources:
    """Packet 34."""

    internal_charger: bool
    home_base: bool

    @classmethod
    def from_raw(cls, raw: int) -> ChargingSources:
        return cls(internal_charger=bool(raw & 1), home_base=bool(raw & 2))


@dataclass(frozen=True)
class LightBumper:
    """Packet 45 (Create 2)."""

    left: bool
    front_left: bool
    center_left: bool
    center_right: bool
    front_right: bool
    right: bool

    @classmethod
    def from_raw(cls, raw: int) -> LightBumper:
        return cls(*(bool(raw >> bit & 1) for bit in range(6)))

    @property
    def any(self) -> bool:
        return any(
            (self.left, self.front_left, self.center_left, self.center_right, self.front_right, self.right)
        )


class ChargingState(IntEnum):
    """Packet 21."""

    NOT_CHARGING = 0
    RECONDITIONING = 1
    FULL = 2
    TRICKLE = 3
    WAITING = 4
    FAULT = 5


# ---------------------------------------------------------------------------------------------------
# Human-readable values

_BIT_NAMES: dict[Model, dict[int, tuple[str, ...]]] = {
    Model.CREATE1: {
        7: ("bump right", "bump left", "drop right", "drop left", "drop caster"),
        14: ("LD1", "LD0", "LD2", "right wheel", "left wheel"),
        18: ("Play", "", "Advance"),
        32: ("DI0", "DI1", "DI2", "DI3", "device detect"),
        34: ("internal charger", "home base"),
    },
    Model.CREATE2: {
        7: ("bump right", "bump left", "drop right", "drop left"),
        14: ("side brush", "", "main brush", "right wheel", "left wheel"),
        18: ("Clean", "Spot", "Dock", "Minute", "Hour", "Day", "Schedule", "Clock"),
        34: ("internal charger", "home base"),
        45: ("left", "front left", "center left", "center right", "front right", "right"),
        58: ("toggling", "disabled"),
    },
}

_CHARGING_STATE_NAMES = ("not charging", "reconditioning", "full", "trickle", "waiting", "fault")


def format_value(model: Model | str, packet_id: int, value: int) -> str:
    """A packet's value for people: named bits, named states, or the number with its unit."""
    model = as_model(model)
    spec = packet_spec(model, packet_id)
    names = _BIT_NAMES[model].get(packet_id)
    if names is not None:
        if value == 0:
            return "none"
        on = [
            names[bit] if bit < len(names) and names[bit] else f"bit{bit}"
            for bit in range(8)
            if value >> bit & 1
        ]
        return ", ".join(on)
    if spec.unit == "bool":
        return "yes" if value else "no"
    if packet_id == 35:
        return Mode(value).name.capitalize() if 0 <= value <= 3 else f"{value} (unknown mode)"
    if packet_id == 21:
        return (
            _CHARGING_STATE_NAMES[value] if 0 <= value < len(_CHARGING_STATE_NAMES) else f"{value} (unknown)"
        )
    if packet_id == 40 and value in (-32768, 32767):
        return "straight"
    if packet_id == 40 and value in (-1, 1):
        return "spin " + ("clockwise" if value == -1 else "counter-clockwise")
    if packet_id == 17 and value == (255 if model is Model.CREATE1 else 0):
        return "none"
    unit = {"degC": "°C"}.get(spec.unit, spec.unit)
    return f"{value} {unit}" if unit else str(value)
