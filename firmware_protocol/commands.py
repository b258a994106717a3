"""Byte encoders for OI commands (docs/oi_notes.md §2.2). Every argument is range-checked, never wrapped.

Each function returns the complete command (opcode and data bytes). A bad argument raises ValueError
naming the argument, its allowed range and the value given. Functions that exist on one model only take
``model`` (defaulting to that model) and raise when given the other one.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from enum import IntEnum

from firmware_protocol.models import Model, as_model, baud_code
from firmware_protocol.opcodes import Opcode
from firmware_protocol.packets import SIZE_TABLE, is_valid_id

#: Drive radius meaning "straight" (sent as 0x8000); 32767 (0x7FFF) and -32768 are accepted too.
RADIUS_STRAIGHT = 32768
RADIUS_STRAIGHT_ALT = 32767
#: Drive radii meaning "turn in place".
RADIUS_SPIN_CW = -1
RADIUS_SPIN_CCW = 1

MAX_WHEEL_SPEED_MM_S = 500
MAX_RADIUS_MM = 2000
MAX_SCRIPT_BYTES = 100
MAX_SONG_NOTES = 16
#: Highest song number per model. Create 2's spec says both "up to four songs" and "0-4"; this codec
#: accepts 0..4 (as libcreate does), a superset of pycreate2's 0..3.
MAX_SONG_NUMBER: dict[Model, int] = {Model.CREATE1: 15, Model.CREATE2: 4}


class WaitEvent(IntEnum):
    """Create 1 Wait Event (158) numbers; send the negative to wait for the inverse (e.g. -BUMP = no bump)."""

    WHEEL_DROP = 1
    FRONT_WHEEL_DROP = 2
    LEFT_WHEEL_DROP = 3
    RIGHT_WHEEL_DROP = 4
    BUMP = 5
    LEFT_BUMP = 6
    RIGHT_BUMP = 7
    VIRTUAL_WALL = 8
    WALL = 9
    CLIFF = 10
    LEFT_CLIFF = 11
    FRONT_LEFT_CLIFF = 12
    FRONT_RIGHT_CLIFF = 13
    RIGHT_CLIFF = 14
    HOME_BASE = 15
    ADVANCE_BUTTON = 16
    PLAY_BUTTON = 17
    DIGITAL_INPUT_0 = 18
    DIGITAL_INPUT_1 = 19
    DIGITAL_INPUT_2 = 20
    DIGITAL_INPUT_3 = 21
    OI_MODE_PASSIVE = 22


def _check(name: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ValueError(f"{name} must be an integer in {lo}..{hi}, got {value!r}")
    return int(value)


def _s16(value: int) -> bytes:
    return value.to_bytes(2, "big", signed=True)


def _only(model: Model | str, wanted: Model, command: str) -> Model:
    model = as_model(model)
    if model is not wanted:
        raise ValueError(f"{command} exists on {wanted.value} only, not on {model.value}")
    return model


# --- mode and link ---------------------------------------------------------------------------------


def start() -> bytes:
    """Start (128): open the OI; the robot enters Passive."""
    return bytes([Opcode.START])


def baud(bps: int) -> bytes:
    """Baud (129) for a rate in bits per second (300..115200); wait 100 ms before using the new rate."""
    return bytes([Opcode.BAUD, baud_code(bps)])


def control() -> bytes:
    """Control (130): deprecated alias of Safe."""
    return bytes([Opcode.CONTROL])


def safe() -> bytes:
    """Safe (131)."""
    return bytes([Opcode.SAFE])


def full() -> bytes:
    """Full (132)."""
    return bytes([Opcode.FULL])


def power(model: Model | str = Model.CREATE2) -> bytes:
    """Power (133, Create 2): power the robot down."""
    _only(model, Model.CREATE2, "Power (133)")
    return bytes([Opcode.POWER])


def stop(model: Model | str = Model.CREATE2) -> bytes:
    """Stop (173, Create 2): the OI goes to Off and streams stop."""
    _only(model, Model.CREATE2, "Stop (173)")
    return bytes([Opcode.STOP])


def reset(model: Model | str = Model.CREATE2) -> bytes:
    """Reset (7, Create 2): as if the battery were pulled; the robot prints a text banner."""
    _only(model, Model.CREATE2, "Reset (7)")
    return bytes([Opcode.RESET])


# --- motion ----------------------------------------------------------------------------------------


def drive(velocity_mm_s: int, radius_mm: int) -> bytes:
    """Drive (137): mean velocity -500..500 mm/s and turn radius -2000..2000 mm (positive = left).

    Special radii: RADIUS_STRAIGHT (32768, also 32767 or -32768) drives straight; RADIUS_SPIN_CW (-1) and
    RADIUS_SPIN_CCW (1) turn in place.
    """
    v = _check("velocity_mm_s", velocity_mm_s, -MAX_WHEEL_SPEED_MM_S, MAX_WHEEL_SPEED_MM_S)
    if radius_mm in (RADIUS_STRAIGHT, -RADIUS_STRAIGHT) and not isinstance(radius_mm, bool):
        radius_bytes = b"\x80\x00"
    elif radius_mm == RADIUS_STRAIGHT_ALT and not isinstance(radius_mm, bool):
        radius_bytes = b"\x7f\xff"
    else:
        try:
            r = _check("radius_mm", radius_mm, -MAX_RADIUS_MM, MAX_RADIUS_MM)
        except ValueError:
            raise ValueError(
                f"radius_mm must be an integer in -{MAX_RADIUS_MM}..{MAX_RADIUS_MM} or RADIUS_STRAIGHT "
                f"({RADIUS_STRAIGHT} or {RADIUS_STRAIGHT_ALT}), got {radius_mm!r}"
            ) from None
        radius_bytes = _s16(r)
    return bytes([Opcode.DRIVE]) + _s16(v) + radius_bytes


def drive_straight(velocity_mm_s: int) -> bytes:
    """Drive (137) straight at -500..500 mm/s."""
    return drive(velocity_mm_s, RADIUS_STRAIGHT)


def spin(speed_mm_s: int, clockwise: bool) -> bytes:
    """Drive (137) turning in place; ``speed_mm_s`` 0..500 is each wheel's speed, the direction is by flag."""
    speed = _check("speed_mm_s", speed_mm_s, 0, MAX_WHEEL_SPEED_MM_S)
    return drive(speed, RADIUS_SPIN_CW if clockwise else RADIUS_SPIN_CCW)


def drive_direct(right_mm_s: int, left_mm_s: int) -> bytes:
    """Drive Direct (145): wheel velocities -500..500 mm/s, right wheel first on the wire."""
    right = _check("right_mm_s", right_mm_s, -MAX_WHEEL_SPEED_MM_S, MAX_WHEEL_SPEED_MM_S)
    left = _check("left_mm_s", left_mm_s, -MAX_WHEEL_SPEED_MM_S, MAX_WHEEL_SPEED_MM_S)
    return bytes([Opcode.DRIVE_DIRECT]) + _s16(right) + _s16(left)


def drive_pwm(right: int, left: int, model: Model | str = Model.CREATE2) -> bytes:
    """Drive PWM (146, Create 2): wheel duty -255..255, right first."""
    _only(model, Model.CREATE2, "Drive PWM (146)")
    r = _check("right", right, -255, 255)
    lft = _check("left", left, -255, 255)
    return bytes([Opcode.DRIVE_PWM]) + _s16(r) + _s16(lft)


# --- LEDs and sound --------------------------------------------------------------------------------

#: LED bits each model has. C1: bit1 Play, bit3 Advance.
#: C2: bit0 Debris, bit1 Spot, bit2 Dock, bit3 Check Robot.
LED_BITS: dict[Model, int] = {Model.CREATE1: 0b1010, Model.CREATE2: 0b1111}


def leds(model: Model | str, bits: int, power_color: int, power_intensity: int) -> bytes:
    """LEDs (139): LED bits (only the model's LEDs), power colour 0 green..255 red, intensity 0..255."""
    model = as_model(model)
    b = _check("bits", bits, 0, 255)
    if b & ~LED_BITS[model]:
        raise ValueError(
            f"bits {bits:#04x} sets LEDs {model.value} lacks; allowed mask {LED_BITS[model]:#04x}"
        )
    color = _check("power_color", power_color, 0, 255)
    intensity = _check("power_intensity", power_intensity, 0, 255)
    return bytes([Opcode.LEDS, b, color, intensity])


def song(number: int, notes: Sequence[tuple[int, int]], model: Model | str) -> bytes:
    """Song (140): define song ``number`` from 1..16 (MIDI note, duration in 1/64 s) pairs.

    Notes 31..127 sound; any other byte value (0..255) is a rest, as the specs say.
    """
    model = as_model(model)
    n = _check("number", number, 0, MAX_SONG_NUMBER[model])
    if not 1 <= len(notes) <= MAX_SONG_NOTES:
        raise ValueError(f"notes must hold 1..{MAX_SONG_NOTES} (note, duration) pairs, got {len(notes)}")
    body = bytearray([Opcode.SONG, n, len(notes)])
    for i, pair in enumerate(notes):
        if len(pair) != 2:
            raise ValueError(f"notes[{i}] must be a (note, duration) pair, got {pair!r}")
        body.append(_check(f"notes[{i}] note", pair[0], 0, 255))
        body.append(_check(f"notes[{i}] duration", pair[1], 0, 255))
    return bytes(body)


def play(number: int, model: Model | str) -> bytes:
    """Play (141) a defined song."""
    model = as_model(model)
    return bytes([Opcode.PLAY, _check("number", number, 0, MAX_SONG_NUMBER[model])])


# --- sensors ---------------------------------------------------------------------------------------


def _checked_ids(model: Model, ids: Iterable[int]) -> list[int]:
    out = list(ids)
    if len(out) > 255:
        raise ValueError(f"ids must hold at most 255 packet ids, got {len(out)}")
    for i, pid in enumerate(out):
        if isinstance(pid, bool) or not isinstance(pid, int) or not is_valid_id(model, pid):
            raise ValueError(f"ids[{i}] = {pid!r} is not a sensor packet or group on {model.value}")
    return out


def sensors(model: Model | str, packet_id: int) -> bytes:
    """Sensors (142): request one packet or group."""
    model = as_model(model)
    _checked_ids(model, [packet_id])
    return bytes([Opcode.SENSORS, packet_id])


def query_list(model: Model | str, ids: Sequence[int]) -> bytes:
    """Query List (149): request several packets or groups; the reply is their data back to back."""
    model = as_model(model)
    checked = _checked_ids(model, ids)
    return bytes([Opcode.QUERY_LIST, len(checked), *checked])


def stream(model: Model | str, ids: Sequence[int]) -> bytes:
    """Stream (148) of packets every 15 ms; an empty list (``148 0``) clears the stream.

    ValueError if the frame's length byte would overflow (ids plus data above 255 bytes).
    """
    model = as_model(model)
    checked = _checked_ids(model, ids)
    body = sum(1 + SIZE_TABLE[model][pid] for pid in checked)
    if body > 255:
        raise ValueError(
            f"a stream of ids {checked} needs {body} bytes per frame; the frame holds at most 255"
        )
    return bytes([Opcode.STREAM, len(checked), *checked])


def pause_resume(resume: bool) -> bytes:
    """Pause/Resume Stream (150): False pauses and keeps the list, True resumes it."""
    return bytes([Opcode.PAUSE_RESUME, 1 if resume else 0])


# --- Create 1 scripts, waits and demos -------------------------------------------------------------


def script(body: bytes, model: Model | str = Model.CREATE1) -> bytes:
    """Script (152, Create 1): store up to 100 bytes of complete commands; an empty body clears it.

    The body must split into whole Create 1 commands: a short command would shift every later byte.
    """
    from firmware_protocol.command_parser import CommandParser, UnknownOpcode

    model = _only(model, Model.CREATE1, "Script (152)")
    body = bytes(body)
    if len(body) > MAX_SCRIPT_BYTES:
        raise ValueError(f"script body must be at most {MAX_SCRIPT_BYTES} bytes, got {len(body)}")
    parser = CommandParser(model)
    for item in parser.feed(body):
        if isinstance(item, UnknownOpcode):
            raise ValueError(f"script body holds byte {item.byte}, not a Create 1 opcode")
    if parser.pending:
        raise ValueError(f"script body ends inside a command: {list(parser.pending)} is incomplete")
    return bytes([Opcode.SCRIPT, len(body)]) + body


def play_script(model: Model | str = Model.CREATE1) -> bytes:
    """Play Script (153, Create 1)."""
    _only(model, Model.CREATE1, "Play Script (153)")
    return bytes([Opcode.PLAY_SCRIPT])


def show_script(model: Model | str = Model.CREATE1) -> bytes:
    """Show Script (154, Create 1): the reply is [len][bytes]; it halts a running stream."""
    _only(model, Model.CREATE1, "Show Script (154)")
    return bytes([Opcode.SHOW_SCRIPT])


def wait_time(tenths: int, model: Model | str = Model.CREATE1) -> bytes:
    """Wait Time (155, Create 1): 0..255 tenths of a second (15 ms resolution)."""
    _only(model, Model.CREATE1, "Wait Time (155)")
    return bytes([Opcode.WAIT_TIME, _check("tenths", tenths, 0, 255)])


def wait_distance(mm: int, model: Model | str = Model.CREATE1) -> bytes:
    """Wait Distance (156, Create 1): signed -32768..32767 mm."""
    _only(model, Model.CREATE1, "Wait Distance (156)")
    return bytes([Opcode.WAIT_DISTANCE]) + _s16(_check("mm", mm, -32768, 32767))


def wait_angle(degrees: int, model: Model | str = Model.CREATE1) -> bytes:
    """Wait Angle (157, Create 1): signed -32768..32767 degrees, counter-clockwise positive."""
    _only(model, Model.CREATE1, "Wait Angle (157)")
    return bytes([Opcode.WAIT_ANGLE]) + _s16(_check("degrees", degrees, -32768, 32767))


def wait_event(event: int, model: Model | str = Model.CREATE1) -> bytes:
    """Wait Event (158, Create 1): an event 1..22 or its inverse -22..-1, sent as a signed byte.

    The range is the spec's event table (1..22); its range line says +-20, which would drop events 21 and 22.
    """
    _only(model, Model.CREATE1, "Wait Event (158)")
    e = _check("event", event, -22, 22)
    if e == 0:
        raise ValueError("event must be in -22..-1 or 1..22, got 0")
    return bytes([Opcode.WAIT_EVENT, e & 0xFF])


def demo(n: int, model: Model | str = Model.CREATE1) -> bytes:
    """Demo (136, Create 1): run demo 0..9, or -1 (sent as 255) to abort."""
    _only(model, Model.CREATE1, "Demo (136)")
    d = -1 if n == 255 and not isinstance(n, bool) else _check("n", n, -1, 9)
    return bytes([Opcode.DEMO, d & 0xFF])


# --- demos, cleaning and accessories ---------------------------------------------------------------


def spot() -> bytes:
    """Spot (134): Create 1 Spot Cover demo / Create 2 spot clean; the robot enters Passive."""
    return bytes([Opcode.SPOT])


def clean() -> bytes:
    """Cover (135, Create 1) / Clean (135, Create 2); the robot enters Passive."""
    return bytes([Opcode.CLEAN])


def max_clean(model: Model | str = Model.CREATE2) -> bytes:
    """Max (136, Create 2); on Create 1 opcode 136 is Demo and takes a data byte (see ``demo``)."""
    _only(model, Model.CREATE2, "Max (136 without data)")
    return bytes([Opcode.MAX_CLEAN])


def seek_dock() -> bytes:
    """Cover and Dock (143, Create 1) / Seek Dock (143, Create 2); the robot enters Passive."""
    return bytes([Opcode.SEEK_DOCK])


def low_side_drivers(bits: int, model: Model | str = Model.CREATE1) -> bytes:
    """Low Side Drivers (138, Create 1): bit0 LD0, bit1 LD1, bit2 LD2 fully on."""
    _only(model, Model.CREATE1, "Low Side Drivers (138)")
    return bytes([Opcode.LOW_SIDE_DRIVERS, _check("bits", bits, 0, 7)])


def pwm_low_side_drivers(ld2: int, ld1: int, ld0: int, model: Model | str = Model.CREATE1) -> bytes:
    """PWM Low Side Drivers (144, Create 1): duty 0..128 each (128 = 100%), LD2 first on the wire."""
    _only(model, Model.CREATE1, "PWM Low Side Drivers (144)")
    duty = [_check(name, v, 0, 128) for name, v in (("ld2", ld2), ("ld1", ld1), ("ld0", ld0))]
    return bytes([Opcode.PWM_LOW_SIDE_DRIVERS, *duty])


def digital_outputs(bits: int, model: Model | str = Model.CREATE1) -> bytes:
    """Digital Outputs (147, Create 1): bits 0..2 drive cargo-bay outputs 0..2."""
    _only(model, Model.CREATE1, "Digital Outputs (147)")
    return bytes([Opcode.DIGITAL_OUTPUTS, _check("bits", bits, 0, 7)])


def send_ir(value: int, model: Model | str = Model.CREATE1) -> bytes:
    """Send IR (151, Create 1): one byte out through low-side driver 1."""
    _only(model, Model.CREATE1, "Send IR (151)")
    return bytes([Opcode.SEND_IR, _check("value", value, 0, 255)])


def motors(bits: int, model: Model | str = Model.CREATE2) -> bytes:
    """Motors (138, Create 2): bit0 side brush, bit1 vacuum, bit2 main brush, bit3 side CW, bit4 main out."""
    _only(model, Model.CREATE2, "Motors (138)")
    return bytes([Opcode.MOTORS, _check("bits", bits, 0, 31)])


def pwm_motors(main_brush: int, side_brush: int, vacuum: int, model: Model | str = Model.CREATE2) -> bytes:
    """PWM Motors (144, Create 2): brushes -127..127 (signed byte), vacuum 0..127."""
    _only(model, Model.CREATE2, "PWM Motors (144)")
    main = _check("main_brush", main_brush, -127, 127)
    side = _check("side_brush", side_brush, -127, 127)
    vac = _check("vacuum", vacuum, 0, 127)
    return bytes([Opcode.PWM_MOTORS, main & 0xFF, side & 0xFF, vac])


def digit_leds_ascii(text: str, model: Model | str = Model.CREATE2) -> bytes:
    """Digit LEDs ASCII (164, Create 2): up to 4 printable characters (32..126), padded with spaces."""
    _only(model, Model.CREATE2, "Digit LEDs ASCII (164)")
    if len(text) > 4 or any(not 32 <= ord(ch) <= 126 for ch in text):
        raise ValueError(f"text must be at most 4 printable ASCII characters, got {text!r}")
    return bytes([Opcode.DIGIT_LEDS_ASCII]) + text.ljust(4).encode("ascii")


def buttons(bits: int, model: Model | str = Model.CREATE2) -> bytes:
    """Buttons (165, Create 2): press buttons in packet 18's layout; released after 1/6 s."""
    _only(model, Model.CREATE2, "Buttons (165)")
    return bytes([Opcode.BUTTONS, _check("bits", bits, 0, 255)])


def set_day_time(day: int, hour: int, minute: int, model: Model | str = Model.CREATE2) -> bytes:
    """Set Day/Time (168, Create 2): day 0 (Sunday)..6, hour 0..23, minute 0..59."""
    _only(model, Model.CREATE2, "Set Day/Time (168)")
    return bytes(
        [
            Opcode.SET_DAY_TIME,
            _check("day", day, 0, 6),
            _check("hour", hour, 0, 23),
            _check("minute", minute, 0, 59),
        ]
    )
