"""The firmware-side command splitter and the script annotator."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_protocol import (
    Command,
    CommandParser,
    Model,
    UnknownOpcode,
    annotate,
    command_data_length,
    opcode_table,
)
from firmware_protocol import commands as c

C1, C2 = Model.CREATE1, Model.CREATE2


def test_split_and_wait_across_feeds() -> None:
    parser = CommandParser(C2)
    assert parser.feed(bytes([128, 131, 137, 0])) == [Command(128, b""), Command(131, b"")]
    assert parser.pending == bytes([137, 0])
    assert parser.feed(bytes([200, 128])) == []
    assert parser.feed(bytes([0, 145])) == [Command(137, bytes([0, 200, 128, 0]))]
    assert parser.pending == bytes([145])
    parser.reset()
    assert parser.pending == b"" and parser.feed(c.start()) == [Command(128, b"")]


def test_opcode_136_differs_by_model() -> None:
    data = bytes([136, 3, 128])
    assert CommandParser(C1).feed(data) == [Command(136, b"\x03"), Command(128, b"")]
    c2 = CommandParser(C2)
    assert c2.feed(data) == [Command(136, b""), UnknownOpcode(3), Command(128, b"")]
    assert c2.unknown_count == 1


def test_variable_length_commands() -> None:
    song = c.song(2, [(60, 8), (62, 8), (64, 16)], C2)
    stream = c.stream(C2, [7, 43, 44])
    parser = CommandParser(C2)
    out: list[Command | UnknownOpcode] = []
    for byte in song + stream + c.query_list(C2, []) + c.stream(C2, []):
        out += parser.feed(bytes([byte]))
    assert [x.raw for x in out if isinstance(x, Command)] == [song, stream, bytes([149, 0]), bytes([148, 0])]
    # A short command swallows what follows, as on the robot.
    parser = CommandParser(C1)
    assert parser.feed(bytes([137, 0, 100]) + c.start() + c.safe()) == [
        Command(137, bytes([0, 100, 128, 131]))
    ]


def test_script_is_one_command() -> None:
    body = c.drive(100, 1) + c.wait_angle(90) + c.drive(0, 0)
    assert CommandParser(C1).feed(c.script(body) + c.play_script()) == [
        Command(152, bytes([13]) + body),
        Command(153, b""),
    ]
    assert CommandParser(C2).feed(bytes([152, 0])) == [UnknownOpcode(152), UnknownOpcode(0)]


@st.composite
def command_bytes(draw: st.DrawFn, model: Model) -> bytes:
    op = draw(st.sampled_from(sorted(opcode_table(model))))
    if op == 140:
        n = draw(st.integers(0, 16))
        return bytes([op, draw(st.integers(0, 255)), n]) + draw(st.binary(min_size=2 * n, max_size=2 * n))
    if op in (148, 149, 152):
        n = draw(st.integers(0, 40))
        return bytes([op, n]) + draw(st.binary(min_size=n, max_size=n))
    n = command_data_length(model, op, b"")
    assert n is not None
    return bytes([op]) + draw(st.binary(min_size=n, max_size=n))


@settings(max_examples=200, deadline=None)
@given(st.data(), st.sampled_from(list(Model)), st.lists(st.integers(0, 400), max_size=6))
def test_commands_come_back_whole_in_any_chunking(data: st.DataObject, model: Model, cuts: list[int]) -> None:
    commands = data.draw(st.lists(command_bytes(model), max_size=10))
    stream = b"".join(commands)
    parser = CommandParser(model)
    out: list[Command | UnknownOpcode] = []
    start = 0
    for cut in [*sorted(x for x in cuts if x <= len(stream)), len(stream)]:
        out += parser.feed(stream[start:cut])
        start = cut
    assert [x.raw for x in out if isinstance(x, Command)] == commands
    assert parser.unknown_count == 0 and parser.pending == b""


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(list(Model)), st.binary(max_size=200))
def test_any_bytes_are_accounted_for(model: Model, data: bytes) -> None:
    parser = CommandParser(model)
    out = parser.feed(data)
    rebuilt = b"".join(x.raw if isinstance(x, Command) else bytes([x.byte]) for x in out) + parser.pending
    assert rebuilt == data


def test_annotate_script() -> None:
    body = c.drive(100, 1) + c.wait_angle(90) + c.drive(0, 0)
    notes = annotate(C1, c.script(body) + c.play_script())
    assert notes[0][0] == c.script(body)
    assert "Drive 100 mm/s, radius spin counter-clockwise; Wait Angle 90 deg; Drive 0 mm/s" in notes[0][1]
    assert notes[1] == (bytes([153]), "Play Script")


def test_annotate_descriptions() -> None:
    raw = (
        c.drive_straight(200)
        + c.wait_distance(500)
        + c.wait_event(-5)
        + c.wait_time(25)
        + c.stream(C1, [7, 19])
        + c.baud(57600)
        + bytes([99])
        + bytes([137, 0])
    )
    texts = [text for _, text in annotate(C1, raw)]
    assert texts == [
        "Drive 200 mm/s, radius straight",
        "Wait Distance 500 mm",
        "Wait Event not 5",
        "Wait Time 2.5 s",
        "Stream [7 bumps and wheel drops, 19 distance]",
        "Baud 57600",
        "unknown opcode 99",
        "incomplete Drive",
    ]
    assert [t for _, t in annotate(C2, c.drive_direct(-100, 250) + c.stop() + c.sensors(C2, 100))] == [
        "Drive Direct right -100 mm/s, left 250 mm/s",
        "Stop",
        "Sensors group 100",
    ]
