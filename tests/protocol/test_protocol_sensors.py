"""Sensor packet codec: golden decodes, round trips for every packet and group on both models."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_protocol import (
    BumpsWheelDrops,
    ChargingSources,
    Create1Buttons,
    Create2Buttons,
    LightBumper,
    Model,
    Overcurrents,
    buttons_from_raw,
    decode_packet,
    decode_query,
    decode_reply,
    encode_packet,
    encode_query,
    encode_reply,
    encoder_delta,
    expand,
    format_value,
    group_table,
    packet_table,
    reply_size,
    to_signed16,
)

C1, C2 = Model.CREATE1, Model.CREATE2
ALL_PACKETS = [(model, pid) for model in Model for pid in packet_table(model)]


def test_golden_decodes() -> None:
    assert decode_packet(C2, 43, bytes.fromhex("03e8")) == 1000
    assert decode_packet(C2, 44, bytes.fromhex("fde8")) == -536
    assert decode_packet(C1, 20, b"\xff\xfe") == -2
    assert decode_packet(C1, 22, b"\xff\xfe") == 65534  # voltage is unsigned
    assert decode_packet(C2, 24, b"\xf6") == -10  # temperature is a signed byte
    assert decode_packet(C2, 15, b"\xf6") == 246  # dirt detect is unsigned (pycreate2 reads it signed)
    with pytest.raises(ValueError, match="takes 2 byte"):
        decode_packet(C2, 43, b"\x03")
    with pytest.raises(ValueError, match="create1"):
        decode_packet(C1, 43, b"\x00\x00")


@pytest.mark.parametrize(("model", "pid"), ALL_PACKETS)
def test_every_packet_round_trips_at_its_limits(model: Model, pid: int) -> None:
    spec = packet_table(model)[pid]
    for value in {spec.minimum, spec.maximum, (spec.minimum + spec.maximum) // 2}:
        raw = encode_packet(model, pid, value)
        assert len(raw) == spec.size
        assert decode_packet(model, pid, raw) == value
    with pytest.raises(ValueError, match=f"packet {pid}"):
        encode_packet(model, pid, spec.maximum + 1)
    with pytest.raises(ValueError, match=f"packet {pid}"):
        encode_packet(model, pid, spec.minimum - 1)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(ALL_PACKETS), st.data())
def test_any_representable_value_round_trips_unstrict(case: tuple[Model, int], data: st.DataObject) -> None:
    model, pid = case
    spec = packet_table(model)[pid]
    bits = 8 * spec.size
    lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if spec.signed else (0, (1 << bits) - 1)
    value = data.draw(st.integers(lo, hi))
    assert decode_packet(model, pid, encode_packet(model, pid, value, strict=False)) == value
    with pytest.raises(ValueError):
        encode_packet(model, pid, hi + 1, strict=False)  # never wraps


def test_strict_range_versus_representable() -> None:
    with pytest.raises(ValueError, match="-500..500"):
        encode_packet(C2, 39, 501)
    assert encode_packet(C2, 39, 501, strict=False) == b"\x01\xf5"
    with pytest.raises(ValueError):
        encode_packet(C1, 7, 32)  # Create 1: 0..31
    with pytest.raises(ValueError):
        encode_packet(C2, 7, 16)  # Create 2 has no caster bit
    with pytest.raises(ValueError):
        encode_packet(C2, 8, True)  # booleans are not packet values


def _sample_values(model: Model, pid: int, seed: int) -> dict[int, int]:
    values = {}
    for k, member in enumerate(expand(model, pid)):
        spec = packet_table(model)[member]
        span = spec.maximum - spec.minimum
        values[member] = spec.minimum + (seed * 7919 + k * 104729) % (span + 1)
    return values


@pytest.mark.parametrize(("model", "gid"), [(m, g) for m in Model for g in group_table(m)])
def test_every_group_reply_round_trips(model: Model, gid: int) -> None:
    for seed in range(3):
        values = _sample_values(model, gid, seed)
        raw = encode_reply(model, gid, values)
        assert len(raw) == reply_size(model, gid)
        decoded = decode_reply(model, gid, raw)
        assert decoded == values and list(decoded) == list(expand(model, gid))
    with pytest.raises(ValueError, match="byte"):
        decode_reply(model, gid, raw[:-1])


def test_group_100_golden_layout() -> None:
    values = _sample_values(C2, 100, 0)
    values.update({7: 3, 19: -15, 43: 1000, 44: -536, 58: 1})
    raw = encode_reply(C2, 100, values)
    assert raw[0] == 3 and raw[12:14] == b"\xff\xf1" and raw[52:56] == bytes.fromhex("03e8fde8")
    assert raw[79] == 1
    # The first 52 bytes are group 6.
    assert decode_reply(C2, 6, raw[:52]) == {pid: values[pid] for pid in range(7, 43)}


def test_encode_reply_needs_every_member() -> None:
    with pytest.raises(ValueError, match="packet 10"):
        encode_reply(C1, 1, {7: 0, 8: 0, 9: 0})


def test_query_list_reply() -> None:
    # `149 2 7 13` returns 2 bytes: bumps, virtual wall (docs/oi_notes.md §2.2).
    assert decode_query(C1, [7, 13], bytes([0x03, 0x01])) == {7: 3, 13: 1}
    raw = encode_packet(C2, 43, 5) + encode_reply(C2, 107, _sample_values(C2, 107, 1))
    assert decode_query(C2, [43, 107], raw) == {43: 5, **_sample_values(C2, 107, 1)}
    with pytest.raises(ValueError, match="2 byte"):
        decode_query(C1, [7, 13], b"\x00")


def test_typed_views() -> None:
    b = BumpsWheelDrops.from_raw(0b10101)
    assert (b.bump_right, b.bump_left, b.drop_right, b.drop_left, b.drop_caster) == (
        True,
        False,
        True,
        False,
        True,
    )
    assert b.raw == 0b10101 and b.any_bump and b.any_drop
    assert not BumpsWheelDrops.from_raw(0).any_bump
    assert Overcurrents.from_raw(C1, 0b00011) == Overcurrents(False, False, ld0=True, ld1=True)
    assert Overcurrents.from_raw(C2, 0b10101) == Overcurrents(True, False, main_brush=True, side_brush=True)
    assert buttons_from_raw(C1, 5) == Create1Buttons(play=True, advance=True)
    c2 = buttons_from_raw(C2, 0b1000_0010)
    assert isinstance(c2, Create2Buttons) and c2.spot and c2.clock and not c2.clean
    assert ChargingSources.from_raw(2) == ChargingSources(internal_charger=False, home_base=True)
    lb = LightBumper.from_raw(0b100001)
    assert lb.left and lb.right and not lb.center_left and lb.any


def test_format_value() -> None:
    assert format_value(C2, 43, 1000) == "1000 counts"
    assert format_value(C1, 7, 0b10001) == "bump right, drop caster"
    assert format_value(C2, 7, 0) == "none"
    assert format_value(C2, 35, 2) == "Safe"
    assert format_value(C2, 35, 4) == "4 (unknown mode)"  # the 6xx off-by-one report (docs/oi_notes.md §5)
    assert format_value(C1, 17, 255) == "none" and format_value(C2, 17, 0) == "none"
    assert format_value(C2, 17, 161) == "161"
    assert format_value(C2, 24, 25) == "25 °C"
    assert format_value(C2, 40, 32767) == "straight" and format_value(C2, 40, -1) == "spin clockwise"
    assert format_value(C2, 9, 1) == "yes" and format_value(C2, 21, 2) == "full"
    for model, pid in ALL_PACKETS:
        assert format_value(model, pid, packet_table(model)[pid].maximum)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 65535), st.integers(-3000, 3000))
def test_encoder_delta_across_rollover(start: int, moved: int) -> None:
    new = (start + moved) & 0xFFFF
    assert encoder_delta(new, start) == moved
    assert encoder_delta(to_signed16(new), to_signed16(start)) == moved  # signed readings too


def test_encoder_delta_examples() -> None:
    # The libcreate wrap cases of docs/oi_notes.md §6. Forward 65530 -> 10 is +16. Backward 10 -> 65530 is -16
    # (65530 - 10 = 65520 = -16 mod 2**16); the note's "true -21" is an arithmetic slip.
    assert encoder_delta(10, 65530) == 16 and encoder_delta(65530, 10) == -16
    assert to_signed16(65535) == -1 and to_signed16(32768) == -32768 and to_signed16(32767) == 32767


def test_encode_query_is_decode_query_inverse() -> None:
    values = _sample_values(C2, 100, 4)
    raw = encode_query(C2, [7, 101, 19], values)
    assert len(raw) == 1 + 28 + 2
    assert decode_query(C2, [7, 101, 19], raw) == {
        7: values[7],
        **{k: values[k] for k in range(43, 59)},
        19: values[19],
    }
