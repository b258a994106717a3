"""Command encoders: golden bytes from docs/oi_notes.md §2.2 and §8, and argument validation."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_protocol import (
    RADIUS_SPIN_CCW,
    RADIUS_SPIN_CW,
    RADIUS_STRAIGHT,
    RADIUS_STRAIGHT_ALT,
    CommandParser,
    Model,
    WaitEvent,
)
from firmware_protocol import commands as c

C1, C2 = Model.CREATE1, Model.CREATE2


def test_single_byte_commands() -> None:
    assert c.start() == b"\x80"
    assert c.control() == bytes([130]) and c.safe() == bytes([131]) and c.full() == bytes([132])
    assert c.power() == bytes([133]) and c.stop() == bytes([173]) and c.reset() == bytes([7])
    assert c.play_script() == bytes([153]) and c.show_script() == bytes([154])


def test_baud() -> None:
    assert c.baud(115200) == bytes([129, 11])
    assert c.baud(19200) == bytes([129, 7])
    with pytest.raises(ValueError, match="not an OI rate"):
        c.baud(12345)


def test_drive_golden_vectors() -> None:
    # docs/oi_notes.md §2.2: -300 mm/s straight; spin at 41 mm/s clockwise.
    assert list(c.drive(-300, RADIUS_STRAIGHT)) == [137, 254, 212, 128, 0]
    assert list(c.drive_straight(-300)) == [137, 254, 212, 128, 0]
    assert list(c.drive(41, RADIUS_SPIN_CW)) == [137, 0, 41, 255, 255]
    assert list(c.spin(41, clockwise=True)) == [137, 0, 41, 255, 255]
    # docs/oi_notes.md §8: PyRoombaAdapter's go_and_back bytes.
    assert c.drive(200, 2000) == bytes.fromhex("89 00 C8 07 D0")
    assert c.spin(41, clockwise=False) == bytes.fromhex("89 00 29 00 01")
    assert c.drive(0, RADIUS_SPIN_CCW) == bytes.fromhex("89 00 00 00 01")
    # The alternative straight values.
    assert c.drive(100, RADIUS_STRAIGHT_ALT)[3:] == b"\x7f\xff"
    assert c.drive(100, -32768)[3:] == b"\x80\x00"
    assert c.drive(500, -2000) == bytes([137, 0x01, 0xF4, 0xF8, 0x30])


@pytest.mark.parametrize(
    ("velocity", "radius", "arg"),
    [(501, 0, "velocity_mm_s"), (-501, 0, "velocity_mm_s"), (0, 2001, "radius_mm"), (0, -2001, "radius_mm"),
     (0, 40000, "radius_mm"), (0, 32766, "radius_mm"), (1.5, 0, "velocity_mm_s"), (True, 0, "velocity_mm_s")],
)  # fmt: skip
def test_drive_rejects_out_of_range(velocity: object, radius: object, arg: str) -> None:
    with pytest.raises(ValueError, match=arg):
        c.drive(velocity, radius)  # type: ignore[arg-type]


def test_spin_rejects_negative_speed() -> None:
    with pytest.raises(ValueError, match="speed_mm_s must be an integer in 0..500, got -1"):
        c.spin(-1, clockwise=True)


@settings(max_examples=200, deadline=None)
@given(st.integers(-500, 500), st.integers(-2000, 2000))
def test_drive_round_trips(velocity: int, radius: int) -> None:
    raw = c.drive(velocity, radius)
    assert raw[0] == 137 and len(raw) == 5
    assert int.from_bytes(raw[1:3], "big", signed=True) == velocity
    assert int.from_bytes(raw[3:5], "big", signed=True) == radius


def test_drive_direct_is_right_first() -> None:
    assert c.drive_direct(right_mm_s=500, left_mm_s=-500) == bytes([145, 0x01, 0xF4, 0xFE, 0x0C])
    assert c.drive_direct(0, 0) == bytes.fromhex("91 00 00 00 00")
    with pytest.raises(ValueError, match="left_mm_s"):
        c.drive_direct(0, 600)


def test_drive_pwm() -> None:
    assert c.drive_pwm(255, -255) == bytes([146, 0x00, 0xFF, 0xFF, 0x01])
    with pytest.raises(ValueError, match="right"):
        c.drive_pwm(256, 0)
    with pytest.raises(ValueError, match="create2 only"):
        c.drive_pwm(0, 0, C1)


def test_leds() -> None:
    assert c.leds(C1, 0b1010, 0, 255) == bytes([139, 10, 0, 255])
    assert c.leds(C2, 0b1111, 255, 128) == bytes([139, 15, 255, 128])
    with pytest.raises(ValueError, match="bits"):
        c.leds(C1, 0b0001, 0, 0)  # Create 1 has no bit-0 LED
    with pytest.raises(ValueError, match="power_intensity"):
        c.leds(C2, 0, 0, 256)


def test_song_and_play() -> None:
    assert c.song(0, [(70, 0)], C2) == bytes.fromhex("8C 00 01 46 00")  # pycreate2's clearSongMemory
    assert c.song(15, [(60, 32), (62, 16)], C1) == bytes([140, 15, 2, 60, 32, 62, 16])
    assert c.play(4, C2) == bytes([141, 4]) and c.play(15, C1) == bytes([141, 15])
    with pytest.raises(ValueError, match="number must be an integer in 0..4"):
        c.song(5, [(60, 8)], C2)
    with pytest.raises(ValueError, match="number"):
        c.play(16, C1)
    with pytest.raises(ValueError, match="1..16"):
        c.song(0, [], C1)
    with pytest.raises(ValueError, match="1..16"):
        c.song(0, [(60, 8)] * 17, C1)
    with pytest.raises(ValueError, match=r"notes\[1\] duration"):
        c.song(0, [(60, 8), (60, 256)], C1)


def test_sensor_requests() -> None:
    assert c.sensors(C2, 100) == bytes([142, 100])
    assert c.query_list(C1, [7, 13]) == bytes([149, 2, 7, 13])  # docs/oi_notes.md §2.2 example
    assert c.stream(C2, [43, 44]) == bytes([148, 2, 43, 44])
    assert c.stream(C2, []) == bytes([148, 0])
    libcreate_c2 = [7, 8, 9, 10, 11, 12, 13, 14, 15, 17, 18, 21, 22, 23, 24, 25, 26, 35, 43, 44, 45, 46,
                    47, 48, 49, 50, 51, 52, 53, 58]  # fmt: skip
    assert c.stream(C2, libcreate_c2) == bytes([148, 30, *libcreate_c2])
    assert c.pause_resume(False) == bytes([150, 0]) and c.pause_resume(True) == bytes([150, 1])
    with pytest.raises(ValueError, match=r"ids\[0\] = 43 is not a sensor packet or group on create1"):
        c.sensors(C1, 43)
    with pytest.raises(ValueError, match=r"ids\[1\]"):
        c.query_list(C2, [7, 59])
    with pytest.raises(ValueError, match="at most 255"):
        c.stream(C2, [100, 100, 100, 100])  # 4 x 81 bytes cannot be framed


def test_script_example_and_waits() -> None:
    # docs/oi_notes.md §2.2: spin CCW at 100 mm/s until 90 degrees, then stop.
    body = c.drive(100, RADIUS_SPIN_CCW) + c.wait_angle(90) + c.drive(0, 0)
    assert list(c.script(body)) == [152, 13, 137, 0, 100, 0, 1, 157, 0, 90, 137, 0, 0, 0, 0]
    assert c.script(b"") == bytes([152, 0])
    assert c.wait_time(255) == bytes([155, 255])
    assert c.wait_distance(-500) == bytes([156, 0xFE, 0x0C])
    assert c.wait_angle(-90) == bytes([157, 0xFF, 0xA6])
    assert c.wait_event(-WaitEvent.BUMP) == bytes([158, 251])  # "no bump", docs/oi_notes.md §2.2
    assert c.wait_event(WaitEvent.OI_MODE_PASSIVE) == bytes([158, 22])
    assert (
        c.demo(-1) == bytes([136, 255]) and c.demo(255) == bytes([136, 255]) and c.demo(9) == bytes([136, 9])
    )


def test_script_and_wait_validation() -> None:
    with pytest.raises(ValueError, match="at most 100"):
        c.script(c.drive(0, 0) * 21)
    with pytest.raises(ValueError, match="ends inside a command"):
        c.script(c.drive(0, 0)[:3])
    with pytest.raises(ValueError, match="not a Create 1 opcode"):
        c.script(bytes([173]))
    for call in (lambda: c.script(b"", C2), lambda: c.wait_time(1, C2), lambda: c.demo(0, "create2")):
        with pytest.raises(ValueError, match="create1 only"):
            call()
    with pytest.raises(ValueError, match="got 0"):
        c.wait_event(0)
    with pytest.raises(ValueError, match="event"):
        c.wait_event(23)
    with pytest.raises(ValueError, match="tenths"):
        c.wait_time(256)
    with pytest.raises(ValueError, match="mm"):
        c.wait_distance(40000)
    with pytest.raises(ValueError, match="n must"):
        c.demo(10)
    for call in (lambda: c.power(C1), lambda: c.stop(C1), lambda: c.reset("create1")):
        with pytest.raises(ValueError, match="create2 only"):
            call()


def test_every_encoder_output_parses_as_exactly_one_command() -> None:
    samples = {
        C1: [
            c.start(), c.baud(57600), c.safe(), c.full(), c.drive(-300, RADIUS_STRAIGHT),
            c.drive_direct(1, 2),
            c.leds(C1, 2, 3, 4), c.song(1, [(60, 1)] * 16, C1), c.play(1, C1), c.sensors(C1, 6),
            c.query_list(C1, [7, 19, 20]), c.stream(C1, []), c.stream(C1, [6]), c.pause_resume(True),
            c.script(c.wait_time(5)), c.play_script(), c.show_script(), c.wait_time(1), c.wait_distance(5),
            c.wait_angle(5), c.wait_event(-3), c.demo(3),
        ],
        C2: [
            c.reset(), c.power(), c.stop(), c.drive_pwm(1, 2), c.leds(C2, 15, 0, 0),
            c.song(4, [(31, 64)], C2),
            c.sensors(C2, 107), c.query_list(C2, [100, 43]), c.stream(C2, [43, 44, 58]),
        ],
    }  # fmt: skip
    for model, raws in samples.items():
        for raw in raws:
            parser = CommandParser(model)
            out = parser.feed(raw)
            assert len(out) == 1 and out[0].raw == raw and parser.pending == b"", (model, raw)  # type: ignore[union-attr]


def test_accessory_encoders() -> None:
    assert c.spot() == bytes([134]) and c.clean() == bytes([135]) and c.seek_dock() == bytes([143])
    assert c.max_clean() == bytes([136])
    assert c.low_side_drivers(0b101) == bytes([138, 5]) and c.motors(13) == bytes([138, 13])
    assert c.pwm_low_side_drivers(128, 64, 0) == bytes([144, 128, 64, 0])
    assert c.pwm_motors(-127, 127, 127) == bytes([144, 0x81, 0x7F, 0x7F])
    assert c.digital_outputs(7) == bytes([147, 7]) and c.send_ir(200) == bytes([151, 200])
    assert c.digit_leds_ascii("GO") == bytes([164, 0x47, 0x4F, 0x20, 0x20])  # padded like pycreate2
    assert c.buttons(0b1) == bytes([165, 1]) and c.set_day_time(6, 23, 59) == bytes([168, 6, 23, 59])
    with pytest.raises(ValueError, match="create2 only"):
        c.max_clean(C1)
    with pytest.raises(ValueError, match="create1 only"):
        c.low_side_drivers(1, C2)
    with pytest.raises(ValueError, match="vacuum"):
        c.pwm_motors(0, 0, 128)
    with pytest.raises(ValueError, match="ld1"):
        c.pwm_low_side_drivers(0, 129, 0)
    with pytest.raises(ValueError, match="printable"):
        c.digit_leds_ascii("HELLO")
    with pytest.raises(ValueError, match="minute"):
        c.set_day_time(0, 0, 60)
    samples = [
        (C2, c.motors(1)), (C2, c.pwm_motors(1, 2, 3)), (C2, c.digit_leds_ascii("ab")),
        (C2, c.set_day_time(1, 2, 3)), (C1, c.send_ir(1)), (C1, c.pwm_low_side_drivers(1, 2, 3)),
    ]  # fmt: skip
    for model, raw in samples:
        out = CommandParser(model).feed(raw)
        assert len(out) == 1 and out[0].raw == raw  # type: ignore[union-attr]
