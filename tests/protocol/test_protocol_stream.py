"""Stream frames: worked examples of docs/oi_notes.md §4, and the parser's resync under hostile input."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from firmware_protocol import (
    Model,
    ParserStats,
    StreamFrame,
    StreamParser,
    checksum,
    encode_frame,
    encode_frame_from,
    expand,
    frame_size,
    group_table,
    packet_table,
)

C1, C2 = Model.CREATE1, Model.CREATE2
LIBCREATE_C1 = [7, 8, 9, 10, 11, 12, 13, 14, 15, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 35]
LIBCREATE_C2 = [7, 8, 9, 10, 11, 12, 13, 14, 15, 17, 18, 21, 22, 23, 24, 25, 26, 35, 43, 44, 45, 46, 47, 48,
                49, 50, 51, 52, 53, 58]  # fmt: skip
BATTERY_LINE = b"bat:   min 0  sec 12  mV 16123  mA -150  tenths-deg 250  mAH 2300  state 5\r\n"


def _values(model: Model, ids: list[int], seed: int) -> dict[int, int]:
    out = {}
    for pid in ids:
        for member in expand(model, pid):
            spec = packet_table(model)[member]
            out[member] = spec.minimum + (seed * 31 + member * 977) % (spec.maximum - spec.minimum + 1)
    return out


def test_worked_example_create2() -> None:
    raw = encode_frame(C2, [(43, 1000), (44, -536)])
    assert list(raw) == [19, 6, 43, 3, 232, 44, 253, 232, 192]
    frames = StreamParser(C2).feed(raw)
    assert frames == [StreamFrame({43: 1000, 44: -536}, (43, 44), raw)]
    assert frames[0].position == 0


def test_worked_example_create1() -> None:
    raw = encode_frame(C1, [(7, 1), (19, 15), (20, -2)])
    assert list(raw) == [19, 8, 7, 1, 19, 0, 15, 20, 255, 254, 170]
    parser = StreamParser(C1)
    assert [f.values for f in parser.feed(raw)] == [{7: 1, 19: 15, 20: -2}]
    assert checksum(raw[:-1]) == 170


def test_create1_document_checksum_is_opt_in() -> None:
    # The C1 document's example sums without the header (ends in 182); C2's version ends in 163.
    doc = bytes([19, 5, 29, 2, 25, 13, 0, 182])
    strict = StreamParser(C1)
    assert strict.feed(doc) == [] and strict.stats.bad_checksums == 1
    tolerant = StreamParser(C1, accept_headerless_checksum=True)
    assert [f.values for f in tolerant.feed(doc)] == [{29: 537, 13: 0}]
    assert [f.values for f in tolerant.feed(bytes([19, 5, 29, 2, 25, 13, 0, 163]))] == [{29: 537, 13: 0}]
    assert encode_frame(C1, [(29, 537), (13, 0)])[-1] == 163


def test_libcreate_frame_sizes() -> None:
    assert frame_size(C1, LIBCREATE_C1) == 49 and frame_size(C2, LIBCREATE_C2) == 75
    assert len(encode_frame_from(C2, LIBCREATE_C2, _values(C2, LIBCREATE_C2, 1))) == 75


def test_group_ids_in_a_stream() -> None:
    ids = [43, 107, 7]
    values = _values(C2, ids, 3)
    raw = encode_frame_from(C2, ids, values)
    (frame,) = StreamParser(C2).feed(raw)
    assert frame.ids == (43, 107, 7) and frame.values == values


def test_emitted_only_after_the_checksum_byte() -> None:
    raw = encode_frame_from(C2, LIBCREATE_C2, _values(C2, LIBCREATE_C2, 2))
    parser = StreamParser(C2)
    assert all(parser.feed(raw[i : i + 1]) == [] for i in range(len(raw) - 1))
    assert parser.buffered == len(raw) - 1
    (frame,) = parser.feed(raw[-1:])
    assert frame.raw == raw and parser.buffered == 0


def test_a_19_inside_data_and_a_cut_frame_do_not_hide_the_next_frame() -> None:
    good = encode_frame(C1, [(19, 0x1313), (7, 19), (20, 19)])  # data full of 0x13
    cut = encode_frame_from(C1, LIBCREATE_C1, _values(C1, LIBCREATE_C1, 5))[:20]
    parser = StreamParser(C1)
    out = []
    for byte in cut + good * 5:
        out += parser.feed(bytes([byte]))
    # The cut frame claims 49 bytes; once they have arrived it fails, and the scan restarts at its byte 1.
    assert [f.raw for f in out] == [good] * 5
    assert [f.position for f in out] == [20 + k * len(good) for k in range(5)]
    assert parser.stats.truncated == 1 and parser.stats.bytes_skipped == 20 and parser.buffered == 0


def test_a_cut_frame_is_rejected_at_once_when_the_ids_are_expected() -> None:
    good = encode_frame(C1, [(19, 0x1313), (7, 19), (20, 19)])
    cut = encode_frame_from(C1, LIBCREATE_C1, _values(C1, LIBCREATE_C1, 5))[:20]
    parser = StreamParser(C1, expected_ids=[19, 7, 20])
    assert [f.raw for f in parser.feed(cut + good)] == [good]
    assert parser.stats.unexpected_ids == 1


def test_a_stray_header_delays_frames_until_it_can_be_judged() -> None:
    good = encode_frame(C1, [(7, 0)])
    parser = StreamParser(C1)
    assert parser.feed(b"\x13" + good) == []  # n = 19 and id 2 (group 2): wait for 22 bytes
    assert [f.raw for f in parser.feed(bytes(16))] == [good]
    # At the end of input, flush() gives up on the pending candidate instead.
    parser = StreamParser(C1)
    assert parser.feed(b"\x13" + good) == []
    assert [f.raw for f in parser.flush()] == [good]
    assert parser.stats.truncated == 1 and parser.stats.bytes_skipped == 1 and parser.buffered == 0


def test_rejections_are_counted() -> None:
    good = encode_frame(C2, [(43, 1), (44, 2)])
    bad_sum = good[:-1] + bytes([(good[-1] + 1) & 0xFF])
    unknown = bytes([19, 2, 99, 0, (-(19 + 2 + 99)) & 0xFF])
    bad_len = bytes([19, 2, 43, 0, 0])  # n = 2 but packet 43 needs 1 + 2 bytes
    empty = bytes([19, 0, 237])
    parser = StreamParser(C2)
    frames = parser.feed(bad_sum + unknown + bad_len + empty + b"Soft reset!\n" + BATTERY_LINE + good)
    assert [f.raw for f in frames] == [good]
    s = parser.stats
    assert (s.frames, s.bad_checksums, s.unknown_ids, s.bad_lengths) == (1, 1, 1, 2)
    assert s.rejected == 4 and parser.buffered == 0
    assert s.bytes_skipped == len(bad_sum + unknown + bad_len + empty) + 12 + len(BATTERY_LINE)
    assert set(s.as_dict()) == {"frames", "bytes_skipped", "bad_lengths", "unknown_ids", "unexpected_ids",
                                "bad_checksums", "truncated"}  # fmt: skip


def test_unknown_id_depends_on_model() -> None:
    raw = encode_frame(C2, [(43, 7)])
    c1 = StreamParser(C1)
    assert c1.feed(raw) == [] and c1.stats.unknown_ids == 1
    assert StreamParser(C2).feed(raw)[0].values == {43: 7}


def test_expected_ids() -> None:
    other = encode_frame(C2, [(43, 1)])
    wanted = encode_frame(C2, [(43, 1), (44, 2)])
    swapped = encode_frame(C2, [(44, 2), (43, 1)])
    parser = StreamParser(C2, expected_ids=[43, 44])
    assert [f.raw for f in parser.feed(other + swapped + wanted)] == [wanted]
    assert parser.stats.unexpected_ids == 2
    with pytest.raises(ValueError):
        StreamParser(C1, expected_ids=[43])


def test_reset() -> None:
    parser = StreamParser(C2)
    parser.feed(b"xx\x13\x06")
    parser.reset()
    assert parser.stats == ParserStats() and parser.buffered == 0
    assert parser.feed(encode_frame(C2, [(43, 1)]))[0].position == 0


def test_encode_frame_validation() -> None:
    with pytest.raises(ValueError, match="at least one"):
        encode_frame(C2, [])
    with pytest.raises(ValueError, match="packet 43"):
        encode_frame(C2, [(43, 40000)])
    with pytest.raises(ValueError):
        encode_frame(C1, [(43, 0)])
    with pytest.raises(ValueError, match="no value for packet 44"):
        encode_frame_from(C2, [43, 44], {43: 0})
    with pytest.raises(ValueError, match="at most 255"):
        encode_frame_from(C2, [100, 100, 100, 100], _values(C2, [100], 0))


# ---------------------------------------------------------------------------------------------------
# Property tests: valid frames mixed with garbage, text and cut frames, fed in random chunks.


@dataclass(frozen=True)
class Piece:
    kind: str  # "frame", "garbage", "text", "cut"
    raw: bytes
    values: dict[int, int] | None = None


@st.composite
def frames(draw: st.DrawFn, model: Model) -> Piece:
    choices = sorted(packet_table(model)) + sorted(group_table(model))
    ids = draw(st.lists(st.sampled_from(choices), min_size=1, max_size=8))
    while sum(1 + len(expand(model, pid)) * 2 for pid in ids) > 255:
        ids.pop()
    values: dict[int, int] = {}
    for pid in ids:
        for member in expand(model, pid):
            spec = packet_table(model)[member]
            values[member] = draw(st.integers(spec.minimum, spec.maximum))
    return Piece("frame", encode_frame_from(model, ids, values), values)


@st.composite
def noise(draw: st.DrawFn, model: Model, allow_header: bool) -> Piece:
    kind = draw(st.sampled_from(["garbage", "text", "cut"] if allow_header else ["garbage", "text"]))
    if kind == "text":
        return Piece(
            "text", draw(st.sampled_from([b"Soft reset!\n", BATTERY_LINE, b"\xfe", b"2015-08-03\r\n"]))
        )
    if kind == "cut":
        raw = draw(frames(model)).raw
        return Piece("cut", raw[: draw(st.integers(1, len(raw) - 1))])
    raw = draw(st.binary(min_size=1, max_size=40))
    if not allow_header:
        raw = raw.replace(b"\x13", b"\x12")
    return Piece("garbage", raw)


@st.composite
def streams(draw: st.DrawFn, allow_header: bool) -> tuple[Model, list[Piece], list[int]]:
    model = draw(st.sampled_from(list(Model)))
    pieces = draw(st.lists(st.one_of(frames(model), noise(model, allow_header)), max_size=12))
    total = sum(len(p.raw) for p in pieces)
    cuts = sorted(draw(st.lists(st.integers(0, total), max_size=10)))
    return model, pieces, cuts


def _feed_chunked(parser: StreamParser, data: bytes, cuts: list[int]) -> list[StreamFrame]:
    out: list[StreamFrame] = []
    start = 0
    for cut in [*cuts, len(data)]:
        out += parser.feed(data[start:cut])
        start = cut
    return out


_PROPERTY = settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@_PROPERTY
@given(streams(allow_header=True))
def test_every_planted_frame_survives_unless_a_spurious_frame_covers_it(
    case: tuple[Model, list[Piece], list[int]],
) -> None:
    model, pieces, cuts = case
    data = b"".join(p.raw for p in pieces)
    planted: dict[int, Piece] = {}
    at = 0
    for piece in pieces:
        if piece.kind == "frame":
            planted[at] = piece
        at += len(piece.raw)
    parser = StreamParser(model)
    out = _feed_chunked(parser, data, cuts)
    whole = StreamParser(model)
    assert whole.feed(data) == out and whole.stats == parser.stats  # independent of the chunking
    out += parser.flush()  # end of input: judge what is still pending
    assert parser.buffered == 0

    # Frames come out in stream order, without overlapping, each exactly the bytes at its position.
    for prev, cur in zip(out, out[1:], strict=False):
        assert prev.position + len(prev.raw) <= cur.position
    for frame in out:
        assert data[frame.position : frame.position + len(frame.raw)] == frame.raw
        if frame.position in planted:
            assert frame.raw == planted[frame.position].raw and frame.values == planted[frame.position].values
    # A planted frame is missing only if a frame found by chance in the noise overlaps it.
    found = {f.position for f in out}
    spurious = [f for f in out if f.position not in planted]
    for pos in planted:
        if pos not in found:
            assert any(f.position < pos < f.position + len(f.raw) for f in spurious), pos
    # Every byte is accounted for, and the result does not depend on the chunking.
    s = parser.stats
    assert len(data) == sum(len(f.raw) for f in out) + s.bytes_skipped + parser.buffered
    assert s.frames == len(out)


@_PROPERTY
@given(streams(allow_header=False))
def test_without_stray_headers_output_is_exactly_the_planted_frames(
    case: tuple[Model, list[Piece], list[int]],
) -> None:
    model, pieces, cuts = case
    data = b"".join(p.raw for p in pieces)
    parser = StreamParser(model)
    out = _feed_chunked(parser, data, cuts)
    planted = [p for p in pieces if p.kind == "frame"]
    assert [f.raw for f in out] == [p.raw for p in planted]
    assert [f.values for f in out] == [p.values for p in planted]
    assert parser.stats.bytes_skipped == sum(len(p.raw) for p in pieces if p.kind != "frame")
    assert parser.stats.rejected == 0 and parser.buffered == 0


@settings(max_examples=400, deadline=None)
@given(st.sampled_from(list(Model)), st.binary(max_size=300), st.lists(st.integers(0, 300), max_size=8),
       st.booleans(), st.booleans())  # fmt: skip
def test_never_raises_on_any_bytes(
    model: Model, data: bytes, cuts: list[int], expect: bool, tolerant: bool
) -> None:
    parser = StreamParser(
        model, expected_ids=[7, 19] if expect else None, accept_headerless_checksum=tolerant
    )
    out = _feed_chunked(parser, data, sorted(c for c in cuts if c <= len(data)))
    assert len(data) == sum(len(f.raw) for f in out) + parser.stats.bytes_skipped + parser.buffered
    assert parser.buffered <= 258  # at most one candidate frame is ever held
    out += parser.flush()
    assert parser.buffered == 0
    assert len(data) == sum(len(f.raw) for f in out) + parser.stats.bytes_skipped
    for frame in out:
        assert sum(frame.raw) & 0xFF in ((0, 19) if tolerant else (0,))


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(streams(allow_header=True))
def test_byte_by_byte_feeding_matches_one_feed(case: tuple[Model, list[Piece], list[int]]) -> None:
    model, pieces, _ = case
    data = b"".join(p.raw for p in pieces)
    whole, single = StreamParser(model), StreamParser(model)
    expected = whole.feed(data) + whole.flush()
    out = [frame for k in range(len(data)) for frame in single.feed(data[k : k + 1])] + single.flush()
    assert out == expected and [f.position for f in out] == [f.position for f in expected]
    assert single.stats == whole.stats
