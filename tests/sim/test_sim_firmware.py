"""The simulated OI firmware through its byte interface: modes, parser, replies, counters, scripts."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.sim import Simulator
from firmware_protocol import commands, decode_reply, geometry, group_table, packet_table, reply_size
from tests.support.sim import ask, open_sim, read_for, s16, wrap_delta

MODE = bytes([142, 35])


def mode_of(port) -> int | None:
    reply = ask(port, MODE, 1)
    return reply[0] if reply else None


# -- modes -------------------------------------------------------------------------------------


@pytest.mark.parametrize("model", ["create1", "create2"])
def test_power_on_is_off_and_every_mode_transition(model: str) -> None:
    port = open_sim(model)
    assert mode_of(port) is None  # Off: only Start is heard
    assert port.sim.stats.ignored_off == 2
    port.write(bytes([128]))
    assert mode_of(port) == 1
    port.write(bytes([131]))
    assert mode_of(port) == 2
    port.write(bytes([132]))
    assert mode_of(port) == 3
    port.write(bytes([131]))  # Full -> Safe only by the Safe command
    assert mode_of(port) == 2
    port.write(bytes([128]))
    assert mode_of(port) == 1
    port.write(bytes([130]))  # Control = Safe
    assert mode_of(port) == 2
    demo_136 = bytes([136, 1]) if model == "create1" else bytes([136])
    demos = [bytes([134]), bytes([135]), bytes([143]), demo_136]
    for demo in demos:
        port.write(bytes([132]) + demo)
        assert mode_of(port) == 1
    if model == "create2":
        port.write(bytes([132, 133]))  # Power -> Passive (C2)
        assert mode_of(port) == 1
        port.write(bytes([131, 173]))  # Stop -> Off
        assert mode_of(port) is None
        port.write(bytes([128]))
        assert mode_of(port) == 1


def test_create1_has_no_stop_power_or_reset() -> None:
    port = open_sim("create1")
    port.write(bytes([128, 131, 173, 133, 7]))
    assert mode_of(port) == 2
    assert port.sim.stats.unknown_opcodes == 3


def test_mode_report_offset_emulates_the_6xx_off_by_one() -> None:
    port = open_sim("create2", mode_offset=1)
    port.write(bytes([128, 132]))
    assert mode_of(port) == 4


def test_actuators_do_nothing_in_passive_but_sensors_answer() -> None:
    port = open_sim("create2")
    port.write(bytes([128, 137, 0, 200, 0x80, 0, 139, 2, 0, 255]))
    read_for(port, 1.0)
    assert port.sim.truth.x_m == 0.0
    assert port.sim.stats.ignored_passive == 2
    assert s16(ask(port, bytes([142, 39]), 2)) == 0  # requested velocity not taken either
    assert mode_of(port) == 1


@pytest.mark.parametrize("change", [bytes([128]), bytes([135]), bytes([173])])
def test_any_change_to_passive_or_off_stops_the_wheels(change: bytes) -> None:
    port = open_sim("create2")
    port.write(bytes([128, 131, 145, 0, 200, 0, 200]))
    read_for(port, 1.0)
    assert port.sim.truth.left_mps > 0.15
    port.write(change)
    read_for(port, 1.0)
    assert (port.sim.truth.left_mps, port.sim.truth.right_mps) == (0.0, 0.0)


# -- parser ------------------------------------------------------------------------------------


def test_short_command_waits_for_its_missing_bytes_and_swallows_what_follows() -> None:
    port = open_sim("create1", accel=1.5)  # the wheels reach -0.5 m/s within the 0.5 s read below
    port.write(bytes([128, 131]))
    port.write(bytes([145, 0, 100]))  # Drive Direct with two of its four data bytes
    read_for(port, 0.5)
    assert port.sim.truth.left_mps == 0.0
    port.write(bytes([142, 35]))  # taken as the left wheel's bytes (142 35 = -29149 -> clamped -500)
    assert read_for(port, 0.5) == b""
    assert port.sim.truth.left_mps == pytest.approx(-0.5)
    assert port.sim.truth.right_mps == pytest.approx(0.1)
    assert mode_of(port) == 2  # the stream of commands is aligned again


def test_unknown_opcodes_are_skipped_and_counted() -> None:
    port = open_sim("create1")
    port.write(bytes([128, 0, 1, 99, 200, 255, 146, 162]))  # 146 and 162 exist only on Create 2
    assert mode_of(port) == 1
    assert port.sim.stats.unknown_opcodes == 7


def test_create1_demo_takes_a_data_byte_create2_max_does_not() -> None:
    c1 = open_sim("create1")
    c1.write(bytes([128, 132, 136, 142, 35]))  # 142 is Demo's data byte; 35 then is unknown
    assert read_for(c1, 0.1) == b""
    c2 = open_sim("create2")
    c2.write(bytes([128, 132, 136, 142, 35]))
    assert read_for(c2, 0.1) == bytes([1])


# -- sensor replies ----------------------------------------------------------------------------


@pytest.mark.parametrize("model", ["create1", "create2"])
def test_every_packet_and_group_reply_has_its_size(model: str) -> None:
    port = open_sim(model)
    port.write(bytes([128]))
    ids = sorted(set(packet_table(model)) | set(group_table(model)))
    for pid in ids:
        port.reset_input_buffer()
        port.write(bytes([142, pid]))
        reply = read_for(port, 0.05)
        assert len(reply) == reply_size(model, pid), pid
        decode_reply(model, pid, reply)  # decodes without error
    if model == "create2":
        assert len(ask(port, bytes([142, 100]), 200)) == 80
    assert len(ask(port, bytes([142, 6]), 200)) == 52
    # ids the model lacks get no reply at all
    for bad in ([43, 100, 101, 59] if model == "create1" else [59, 102, 200]):
        port.reset_input_buffer()
        port.write(bytes([142, bad]))
        assert read_for(port, 0.05) == b""
    assert port.sim.stats.bad_requests >= 3


#: Battery voltage (mV) and charge (mAh) fall as the robot runs: how far they may move during the reads.
_DRAINING = {22: 5, 25: 2}


def _assert_singles_match(port, model: str, group: dict[int, int]) -> None:
    """Each member of a group read on its own with Sensors (142 id) gives the group's value."""
    replies = {pid: ask(port, bytes([142, pid]), reply_size(model, pid)) for pid in group}
    singles = {pid: decode_reply(model, pid, reply)[pid] for pid, reply in replies.items()}
    for pid, slack in _DRAINING.items():
        assert group[pid] - slack <= singles.pop(pid) <= group[pid], pid
    assert singles == {pid: v for pid, v in group.items() if pid not in _DRAINING}


def test_group_100_contents_line_up_with_the_single_packets() -> None:
    # Drive a little (encoder counts), stop, then a cliff under the right sensor while standing (no reflex).
    port = open_sim("create2", battery_charge=2000, battery_capacity=2500, cliff_at="1.0:right")
    port.write(bytes([128, 131]) + commands.drive_direct(150, 100))  # right 150, left 100 mm/s
    read_for(port, 0.6)
    port.write(commands.drive_direct(0, 0))
    read_for(port, 0.6)
    ask(port, bytes([149, 2, 19, 20]), 4)  # settle the since-last-read counters
    values = decode_reply("create2", 100, ask(port, bytes([142, 100]), 80))
    assert values[35] == 2 and values[26] == 2500 and 1990 <= values[25] <= 2000
    assert values[17] == 0 and values[24] == 25 and values[23] < 0
    assert values[12] == 1 and values[43] > 0 and values[44] > values[43]  # right wheel ran faster
    members = group_table("create2")[100]
    assert sorted(values) == list(members) == list(range(7, 59))
    _assert_singles_match(port, "create2", values)
    c1 = open_sim("create1")
    c1.write(bytes([128]))
    group6 = decode_reply("create1", 6, ask(c1, bytes([142, 6]), 52))
    assert group6[17] == 255  # no IR on Create 1
    assert group6[32] == 0x10  # device detect high
    assert sorted(group6) == list(group_table("create1")[6])
    _assert_singles_match(c1, "create1", group6)


def test_query_list_replies_in_the_order_asked() -> None:
    port = open_sim("create2")
    port.write(bytes([128, 131]))
    assert ask(port, bytes([149, 2, 7, 13]), 10) == bytes([0, 0])
    reply = ask(port, bytes([149, 3, 35, 26, 35]), 10)
    assert len(reply) == 4 and reply[0] == 2 and reply[3] == 2
    assert len(ask(port, bytes([149, 2, 100, 6]), 200)) == 132


# -- counters ----------------------------------------------------------------------------------


def test_distance_and_angle_are_deltas_since_the_last_read() -> None:
    port = open_sim("create1")
    port.write(bytes([128, 131]))
    ask(port, bytes([149, 2, 19, 20]), 4)
    port.write(bytes([137, 0, 200, 0x80, 0]))
    read_for(port, 2.0)
    truth_x = port.sim.truth.x_m
    reply = ask(port, bytes([149, 2, 19, 20]), 4)
    assert s16(reply[0:2]) == pytest.approx(truth_x * 1000, abs=1.0)
    assert s16(reply[2:4]) == 0
    port.write(bytes([137, 0, 0, 0, 0]))
    read_for(port, 1.0)
    ask(port, bytes([142, 19]), 2)
    assert s16(ask(port, bytes([142, 19]), 2)) == 0  # nothing moved since the last read
    port.write(bytes([137, 0xFF, 0x38, 0x80, 0]))  # backward 200 mm/s
    read_for(port, 1.0)
    assert s16(ask(port, bytes([142, 19]), 2)) < -100


@pytest.mark.parametrize(("remainder", "expect_lost"), [("drop", True), ("keep", False)])
def test_angle_remainder_policy_at_high_poll_rates(remainder: str, expect_lost: bool) -> None:
    # A slow spin polled every 15 ms: under 1° per read. Dropping the remainder loses it all.
    port = open_sim("create1", remainder=remainder)
    port.write(bytes([128, 131, 137, 0, 50, 0, 1]))  # 50 mm/s spin CCW: ~22°/s
    total = 0
    for _ in range(200):
        total += s16(ask(port, bytes([142, 20]), 2))
        port.clock.sleep(0.015)
    total += s16(ask(port, bytes([142, 20]), 2))
    truth_deg = math.degrees(port.sim.truth.heading_rad)
    if expect_lost:
        assert total == 0 and truth_deg > 30
    else:
        assert 0 <= truth_deg - total < 1.0  # only the unread fraction is missing


def test_default_remainder_is_drop_on_create1_and_keep_on_create2() -> None:
    assert open_sim("create1").sim.firmware.remainder_keep is False
    assert open_sim("create2").sim.firmware.remainder_keep is True


def test_encoders_count_in_the_commanded_direction_and_wrap() -> None:
    port = open_sim("create2", accel=2.0)
    port.write(bytes([128, 131]))
    mm = geometry("create2").mm_per_count

    def counts() -> tuple[int, int]:
        reply = ask(port, bytes([142, 101]), 28)
        return s16(reply[0:2]), s16(reply[2:4])

    c0 = counts()
    port.write(bytes([145, 0xFF, 0x9C, 0, 100]))  # right -100, left +100 (spin clockwise)
    read_for(port, 1.0)
    c1 = counts()
    assert c1[0] - c0[0] > 0 and c1[1] - c0[1] < 0
    # A zero command while the wheels still coast: counts go up on both, even the backward one.
    port.write(bytes([145, 0, 0, 0, 0]))
    read_for(port, 0.01)
    coast_start = counts()
    read_for(port, 0.5)
    coast_end = counts()
    assert coast_end[1] > coast_start[1] and coast_end[0] > coast_start[0]
    # Forward 500 mm/s for 35 s = 17.5 m > 14.57 m: the signed counter wraps; deltas still add up.
    port.write(bytes([145, 1, 0xF4, 1, 0xF4]))
    first_tick = len(port.sim.trace)
    previous, total, wrapped = counts(), 0, False
    for _ in range(35):
        read_for(port, 1.0)
        now = counts()
        wrapped |= now[0] < previous[0]
        total += wrap_delta(now[0], previous[0])
        previous = now
    assert wrapped
    trace = port.sim.trace[first_tick - 1 :]
    path = sum(math.hypot(b.x_m - a.x_m, b.y_m - a.y_m) for a, b in zip(trace, trace[1:], strict=False))
    assert path > 17.0
    assert total * mm / 1000 == pytest.approx(path, abs=0.01)


def test_requested_velocity_and_radius_packets() -> None:
    port = open_sim("create2")
    port.write(bytes([128, 131]) + commands.drive(-300, 500))
    reply = ask(port, bytes([142, 5]), 12)  # group 5: 35..42
    values = decode_reply("create2", 5, reply)
    assert values[39] == -300 and values[40] == 500
    assert values[41] < values[42] < 0  # backward on a left radius: the right wheel is faster backward
    port.write(commands.drive_direct(120, -80))
    values = decode_reply("create2", 5, ask(port, bytes([142, 5]), 12))
    assert (values[39], values[40], values[41], values[42]) == (0, 0, 120, -80)


def test_battery_drains_faster_while_driving() -> None:
    port = open_sim("create2")
    port.write(bytes([128, 131]))

    def battery() -> dict[int, int]:
        return decode_reply("create2", 3, ask(port, bytes([142, 3]), 10))

    b0 = battery()
    read_for(port, 60.0)
    b1 = battery()
    port.write(bytes([145, 1, 0xF4, 1, 0xF4]))
    read_for(port, 60.0)
    b2 = battery()
    idle_drain, moving_drain = b0[25] - b1[25], b1[25] - b2[25]
    assert idle_drain >= 1 and moving_drain > 2 * idle_drain
    assert b2[22] < b1[22] <= b0[22]
    assert b2[23] < b1[23] < 0


# -- Create 1 scripts and waits ----------------------------------------------------------------


def test_create1_script_spins_ninety_degrees_with_wait_angle() -> None:
    port = open_sim("create1")
    script = bytes([152, 13, 137, 0, 100, 0, 1, 157, 0, 90, 137, 0, 0, 0, 0])
    port.write(bytes([128, 131]) + script)
    assert ask(port, bytes([154]), 14) == bytes([13]) + script[2:]
    port.write(bytes([153]))
    read_for(port, 5.0)
    heading = math.degrees(port.sim.truth.heading_rad)
    assert heading == pytest.approx(90, abs=3)  # plus the coast after the stop
    assert port.sim.truth.left_mps == 0.0


def test_create1_wait_time_ignores_all_input_while_waiting() -> None:
    port = open_sim("create1")
    port.write(bytes([128, 131, 155, 20]))  # wait 2 s
    port.clock.sleep(0.1)
    assert ask(port, MODE, 1) == b""
    port.clock.sleep(1.0)
    assert ask(port, MODE, 1) == b""
    port.clock.sleep(1.0)
    assert ask(port, MODE, 1) == bytes([2])
    assert port.sim.stats.ignored_waiting == 4


def test_create1_wait_distance_and_event_in_a_script() -> None:
    port = open_sim("create1", box="1,-1,2,1")
    body = bytes([137, 0, 200, 0x80, 0, 156, 0x01, 0xF4, 137, 0, 0, 0, 0])  # 500 mm then stop
    port.write(bytes([128, 131, 152, len(body)]) + body + bytes([153]))
    read_for(port, 5.0)
    assert port.sim.truth.x_m == pytest.approx(0.5, abs=0.03)
    # Wait for a bump: drive toward the box until it is hit (box face at x = 1, radius 0.17).
    body = bytes([137, 0, 200, 0x80, 0, 158, 5, 137, 0, 0, 0, 0])
    port.write(bytes([152, len(body)]) + body + bytes([153]))
    read_for(port, 5.0)
    assert port.sim.truth.x_m == pytest.approx(1.0 - 0.17, abs=0.005)
    assert port.sim.truth.left_mps == 0.0
    assert ask(port, bytes([142, 7]), 1) == bytes([3])


def test_create1_script_ending_in_play_script_loops() -> None:
    port = open_sim("create1")
    body = bytes([137, 0, 100, 0, 1, 155, 5, 137, 0, 0, 0, 0, 155, 5, 153])
    port.write(bytes([128, 131, 152, len(body)]) + body + bytes([153]))
    read_for(port, 3.7)
    moving = [t.right_mps > 0 for t in port.sim.trace]
    starts = sum(1 for a, b in zip(moving, moving[1:], strict=False) if b and not a)
    assert starts >= 3  # spun, stopped, spun again ...


def test_play_while_playing_is_ignored_on_create1_restarts_on_create2() -> None:
    for model, expected in (("create1", 0), ("create2", 1)):
        port = open_sim(model)
        port.write(bytes([128, 131, 140, 0, 1, 60, 64, 140, 1, 1, 62, 64, 141, 0]))
        port.clock.sleep(0.1)
        port.write(bytes([141, 1]))
        assert ask(port, bytes([149, 2, 36, 37]), 2) == bytes([expected, 1])
        port.clock.sleep(1.5)
        assert ask(port, bytes([142, 37]), 1) == bytes([0])


# -- Create 2 specials -------------------------------------------------------------------------


def test_create2_reset_prints_its_banner_and_goes_off() -> None:
    port = open_sim("create2")
    port.write(bytes([128, 131, 7]))
    text = read_for(port, 6.5)
    assert text.startswith(b"Soft reset!\n")
    assert b"\xfe" in text and b"release" in text and text.count(b"bat:") == 2
    assert mode_of(port) is None
    port.write(bytes([128]))
    read_for(port, 0.1)
    assert mode_of(port) == 1
    assert b"bat:" not in read_for(port, 2.0)  # the battery lines stop once the OI is started


def test_create2_buttons_command_presses_for_a_sixth_of_a_second() -> None:
    port = open_sim("create2")
    port.write(bytes([128, 165, 0x02]))
    port.clock.sleep(0.05)
    assert ask(port, bytes([142, 18]), 1) == bytes([2])
    port.clock.sleep(0.2)
    assert ask(port, bytes([142, 18]), 1) == bytes([0])


# -- baud --------------------------------------------------------------------------------------


def test_baud_command_moves_the_robot_and_a_wrong_host_baud_hears_nothing() -> None:
    port = open_sim("create2")
    port.write(bytes([128, 129, 7]))  # 19200
    assert mode_of(port) is None  # host still at 115200: silence
    port.baudrate = 19200
    port.clock.sleep(0.1)
    assert mode_of(port) == 1
    wrong = open_sim("create1", baudrate=115200)
    wrong.write(bytes([128]))
    assert mode_of(wrong) is None
    assert open_sim("create1", baud=19200, baudrate=19200).sim.firmware.baud == 19200


# -- properties --------------------------------------------------------------------------------

_SESSION = (
    bytes([128, 131])
    + commands.drive(200, 500)
    + bytes([142, 19, 149, 3, 20, 35, 7])
    + commands.drive_direct(-100, 150)
    + bytes([148, 2, 43, 44, 142, 100])
)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(1, len(_SESSION) - 1), max_size=8, unique=True))
def test_splitting_the_host_bytes_anywhere_changes_nothing(cuts: list[int]) -> None:
    def run(pieces: list[bytes]) -> tuple[bytes, object]:
        sim = Simulator("create2")
        for piece in pieces:
            sim.receive(piece)
            sim.clock.sleep(0.0001)  # later writes, same 15 ms tick
        sim.clock.sleep(1.0)
        return sim.take_output(), sim.truth

    bounds = [0, *sorted(cuts), len(_SESSION)]
    pieces = [_SESSION[a:b] for a, b in zip(bounds, bounds[1:], strict=False)]
    whole = run([_SESSION] + [b""] * (len(pieces) - 1))
    split = run(pieces)
    assert split[0] == whole[0]
    assert split[1] == whole[1]


def test_create1_at_115200_loses_bytes_sent_closer_than_200_us() -> None:
    port = open_sim("create1", baud=115200, baudrate=115200)
    port.write(bytes([128, 142, 35]))  # back to back: 87 µs apart
    assert read_for(port, 0.1) == b""
    assert port.sim.stats.lost_pacing >= 1
    for byte in (128, 142, 35):  # paced
        port.write(bytes([byte]))
        port.clock.sleep(0.0002)
    assert port.read(1) == bytes([1])
