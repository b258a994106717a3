"""The OI as data: opcodes, data-byte counts, packets, groups, model constants (docs/oi_notes.md §1-3, §6)."""

from __future__ import annotations

import math

import pytest

from firmware_protocol import (
    BAUD_CODES,
    DEFAULT_BAUD,
    Mode,
    Model,
    Opcode,
    PacketId,
    baud_code,
    command_data_length,
    expand,
    geometry,
    group_table,
    is_valid_id,
    opcode_table,
    packet_table,
    reply_size,
)

C1, C2 = Model.CREATE1, Model.CREATE2


def test_baud_codes_and_defaults() -> None:
    assert DEFAULT_BAUD == {C1: 57600, C2: 115200}
    assert [BAUD_CODES[c] for c in range(12)] == [
        300, 600, 1200, 2400, 4800, 9600, 14400, 19200, 28800, 38400, 57600, 115200
    ]  # fmt: skip
    assert baud_code(115200) == 11 and baud_code(19200) == 7 and baud_code(300) == 0
    for bad in (0, 56000, 230400, -1):
        with pytest.raises(ValueError, match="not an OI rate"):
            baud_code(bad)


def test_geometry() -> None:
    g1, g2 = geometry(C1), geometry("create2")
    assert g1.wheel_base_m == 0.258 and g1.counts_per_rev is None and g1.mm_per_count is None
    assert g2.wheel_base_m == 0.235 and g2.wheel_diameter_m == 0.072 and g2.counts_per_rev == 508.8
    assert g2.mm_per_count == pytest.approx(0.444565, abs=1e-6)
    # 32767 counts is about 14.57 m of travel (docs/oi_notes.md §6).
    assert 32767 * g2.mm_per_count / 1000 == pytest.approx(14.57, abs=0.01)
    assert math.isclose(g2.mm_per_count * g2.counts_per_rev, math.pi * 72.0)


# Data-byte counts from the opcode map, per model; None = variable length.
_C1_COUNTS = {
    128: 0, 129: 1, 130: 0, 131: 0, 132: 0, 134: 0, 135: 0, 136: 1, 137: 4, 138: 1, 139: 3, 140: None,
    141: 1, 142: 1, 143: 0, 144: 3, 145: 4, 147: 1, 148: None, 149: None, 150: 1, 151: 1, 152: None,
    153: 0, 154: 0, 155: 1, 156: 2, 157: 2, 158: 1,
}  # fmt: skip
_C2_COUNTS = {
    7: 0, 128: 0, 129: 1, 130: 0, 131: 0, 132: 0, 133: 0, 134: 0, 135: 0, 136: 0, 137: 4, 138: 1, 139: 3,
    140: None, 141: 1, 142: 1, 143: 0, 144: 3, 145: 4, 146: 4, 148: None, 149: None, 150: 1, 162: 2,
    163: 4, 164: 4, 165: 1, 167: 15, 168: 3, 173: 0,
}  # fmt: skip


@pytest.mark.parametrize(("model", "counts"), [(C1, _C1_COUNTS), (C2, _C2_COUNTS)])
def test_opcode_table_matches_the_map(model: Model, counts: dict[int, int | None]) -> None:
    table = opcode_table(model)
    assert {op: spec.data_bytes for op, spec in table.items()} == counts
    for op, spec in table.items():
        assert spec.opcode == op and spec.name and spec.description
        assert spec.modes <= {Mode.OFF, Mode.PASSIVE, Mode.SAFE, Mode.FULL}
        # Actuator commands act in Safe and Full only; everything else also in Passive.
        assert spec.actuator == (spec.modes == {Mode.SAFE, Mode.FULL})


def test_opcode_modes_and_names() -> None:
    t1, t2 = opcode_table(C1), opcode_table(C2)
    assert Mode.OFF in t1[128].modes and Mode.OFF in t2[7].modes and Mode.OFF not in t2[131].modes
    for op in (137, 139, 141, 145):
        assert t1[op].actuator and t2[op].actuator
    for op in (128, 129, 140, 142, 148, 149, 150):
        assert not t1[op].actuator
    assert t1[136].name == "Demo" and t2[136].name == "Max"
    assert t1[138].name == "Low Side Drivers" and t2[138].name == "Motors"
    assert Opcode.DEMO is Opcode.DEMO_OR_MAX and Opcode.MOTORS is Opcode.LOW_SIDE_OR_MOTORS
    assert Opcode(173) is Opcode.STOP and Opcode(7) is Opcode.RESET
    # Every opcode of either model is in the enum.
    assert set(t1) | set(t2) <= {int(op) for op in Opcode}


def test_command_data_length_variable_commands() -> None:
    assert command_data_length(C1, 136, b"") == 1
    assert command_data_length(C2, 136, b"") == 0
    assert command_data_length(C2, 140, b"") is None
    assert command_data_length(C2, 140, b"\x00") is None
    assert command_data_length(C2, 140, b"\x00\x03") == 8
    assert command_data_length(C1, 148, b"") is None
    assert command_data_length(C1, 148, b"\x00") == 1
    assert command_data_length(C1, 149, b"\x02") == 3
    assert command_data_length(C1, 152, b"\x0d") == 14
    with pytest.raises(ValueError, match="not an OI command on create2"):
        command_data_length(C2, 152, b"")
    with pytest.raises(ValueError, match="create1"):
        command_data_length(C1, 173, b"")


def test_packet_ids_per_model() -> None:
    assert sorted(packet_table(C1)) == list(range(7, 43))
    assert sorted(packet_table(C2)) == list(range(7, 59))
    assert PacketId.LEFT_ENCODER == 43 and PacketId.STASIS == 58 and PacketId.CLIFF_RIGHT_SIGNAL == 31
    for model in (C1, C2):
        for pid, spec in packet_table(model).items():
            assert spec.id == pid and spec.size in (1, 2) and spec.minimum <= spec.maximum
            bits = 8 * spec.size
            lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if spec.signed else (0, (1 << bits) - 1)
            assert lo <= spec.minimum and spec.maximum <= hi, pid


def test_packet_model_differences() -> None:
    p1, p2 = packet_table(C1), packet_table(C2)
    assert (p1[7].maximum, p2[7].maximum) == (31, 15)  # caster drop bit on Create 1 only
    assert (p1[15].maximum, p2[15].maximum) == (0, 255)  # unused vs dirt detect
    assert "255 = none" in p1[17].description and "0 = none" in p2[17].description
    assert (p1[18].maximum, p2[18].maximum) == (5, 255)
    assert (p1[27].maximum, p2[27].maximum) == (4095, 1023)
    assert (p1[33].maximum, p2[33].maximum) == (1023, 0)
    assert p1[33].size == p2[33].size == 2 and p1[32].size == p2[32].size == 1
    assert (p1[36].maximum, p2[36].maximum) == (15, 4)
    assert (p1[38].maximum, p2[38].maximum) == (43, 108)
    assert p2[43].signed and p2[44].signed and p2[43].unit == "counts"
    assert all(p2[i].signed for i in (19, 20, 23, 24, 39, 40, 41, 42, 54, 55, 56, 57))
    assert not any(p2[i].signed for i in (22, 25, 26, 27, 28, 29, 30, 31, 46, 47, 48, 49, 50, 51))
    assert (p2[39].minimum, p2[39].maximum) == (-500, 500)
    assert p2[22].unit == "mV" and p2[23].unit == "mA" and p2[24].unit == "degC" and p2[20].unit == "deg"


@pytest.mark.parametrize(
    ("model", "expected"),
    [
        (C1, {0: 26, 1: 10, 2: 6, 3: 10, 4: 14, 5: 12, 6: 52}),
        (C2, {0: 26, 1: 10, 2: 6, 3: 10, 4: 14, 5: 12, 6: 52, 100: 80, 101: 28, 106: 12, 107: 9}),
    ],
)
def test_group_byte_totals(model: Model, expected: dict[int, int]) -> None:
    assert {gid: reply_size(model, gid) for gid in group_table(model)} == expected
    groups = group_table(model)
    assert groups[0] == tuple(range(7, 27)) and groups[6] == tuple(range(7, 43))


def test_group_100_offsets_match_the_reference() -> None:
    # docs/oi_notes.md §3 lists the byte offset of every id inside group 100.
    offsets = {7: 0, 19: 12, 20: 14, 21: 16, 22: 17, 24: 21, 27: 26, 32: 36, 33: 37, 34: 39, 35: 40,
               39: 44, 43: 52, 44: 54, 45: 56, 46: 57, 52: 69, 53: 70, 54: 71, 57: 77, 58: 79}  # fmt: skip
    at, found = 0, {}
    for pid in expand(C2, 100):
        found[pid] = at
        at += reply_size(C2, pid)
    assert at == 80
    assert {pid: found[pid] for pid in offsets} == offsets


def test_expand_and_validity() -> None:
    assert expand(C2, 107) == (54, 55, 56, 57, 58)
    assert expand(C1, 19) == (19,)
    assert is_valid_id(C1, 42) and not is_valid_id(C1, 43) and not is_valid_id(C1, 100)
    assert is_valid_id(C2, 100) and is_valid_id(C2, 107) and not is_valid_id(C2, 102)
    assert not is_valid_id(C2, 59) and not is_valid_id(C2, 255)
    for bad in (43, 100, 59, -1, 256):
        with pytest.raises(ValueError, match="create1"):
            reply_size(C1, bad)
    with pytest.raises(ValueError):
        expand(C2, 102)
