"""Stream (148) frames: encoder, checksum and an incremental, resynchronising parser (docs/oi_notes.md §4).

Frame: ``[19][n][id1][data1...]...[checksum]``; n counts the id and data bytes; the low byte of the sum
of every frame byte, header and checksum included, is 0. (Create 1's document leaves the header out of
its worked example; every driver includes it, so the parser does too, and can accept either.)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields

from firmware_protocol.models import Model, as_model
from firmware_protocol.packets import SIZE_TABLE, expand, group_table, packet_table, reply_size
from firmware_protocol.sensors import encode_packet

HEADER = 19


def checksum(frame_without_checksum: bytes) -> int:
    """The byte that makes the frame's total (header included) 0 mod 256."""
    return -sum(frame_without_checksum) & 0xFF


def frame_size(model: Model | str, ids: Sequence[int]) -> int:
    """Bytes on the wire per frame for a stream of these ids (header, n and checksum included)."""
    return 3 + sum(1 + reply_size(model, pid) for pid in ids)


def _frame(body: bytes) -> bytes:
    if not body:
        raise ValueError("a stream frame needs at least one packet")
    if len(body) > 255:
        raise ValueError(f"a stream frame holds at most 255 id and data bytes, got {len(body)}")
    head = bytes([HEADER, len(body)]) + body
    return head + bytes([checksum(head)])


def encode_frame(model: Model | str, packets: Sequence[tuple[int, int]], *, strict: bool = True) -> bytes:
    """A frame carrying single packets ``(id, value)`` in the order given; ValueError on a bad id or value."""
    model = as_model(model)
    body = bytearray()
    for pid, value in packets:
        body.append(pid)
        body += encode_packet(model, pid, value, strict=strict)
    return _frame(bytes(body))


def encode_frame_from(
    model: Model | str, ids: Sequence[int], values: Mapping[int, int], *, strict: bool = True
) -> bytes:
    """The frame for a stream of ``ids`` (groups allowed) taking each member's value from ``values``."""
    model = as_model(model)
    body = bytearray()
    for pid in ids:
        body.append(pid)
        for member in expand(model, pid):
            if member not in values:
                raise ValueError(f"no value for packet {member} in a frame of ids {list(ids)}")
            body += encode_packet(model, member, values[member], strict=strict)
    return _frame(bytes(body))


@dataclass(frozen=True)
class StreamFrame:
    """One valid frame: member id -> decoded value, the ids in frame order (groups as sent), the raw bytes.

    ``position`` is the stream offset of its header byte since the parser was made or reset (not
    compared, so equal frames compare equal wherever they were found).
    """

    values: dict[int, int]
    ids: tuple[int, ...]
    raw: bytes
    position: int = field(default=-1, compare=False)


@dataclass
class ParserStats:
    """What a StreamParser accepted and dropped since it was made or reset.

    Every byte fed is accounted for: ``bytes fed = sum of emitted frame lengths + bytes_skipped +
    bytes still buffered``. Each candidate header rejected by ``feed`` lands in exactly one of
    bad_lengths, unknown_ids, unexpected_ids or bad_checksums; ``truncated`` also counts those that were
    overlapped by the next valid frame, and on its own the candidates that ``flush`` gave up on.
    """

    frames: int = 0  #: valid frames emitted
    bytes_skipped: int = 0  #: bytes dropped: garbage, text, and the 19 of each rejected candidate
    bad_lengths: int = 0  #: candidates whose n was 0 or did not match their ids' packet sizes
    unknown_ids: int = 0  #: candidates naming an id that is no packet or group of the model
    unexpected_ids: int = 0  #: well-formed candidates whose ids differ from the expected list
    bad_checksums: int = 0  #: well-formed candidates whose checksum failed
    #: rejected candidates that overlapped the next valid frame (a frame cut short), plus candidates
    #: still incomplete when flush() declared the end of input
    truncated: int = 0

    @property
    def rejected(self) -> int:
        """Candidate headers rejected for any reason."""
        return self.bad_lengths + self.unknown_ids + self.unexpected_ids + self.bad_checksums

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


# Per model, per id: the members' (id, offset from the id's first data byte, size, signed) for decoding.
_Decoder = tuple[tuple[int, int, int, bool], ...]


def _decoders(model: Model) -> tuple[_Decoder | None, ...]:
    packets, groups = packet_table(model), group_table(model)
    table: list[_Decoder | None] = []
    for pid in range(256):
        if pid in packets:
            members: tuple[int, ...] = (pid,)
        elif pid in groups:
            members = groups[pid]
        else:
            table.append(None)
            continue
        offset, rows = 0, []
        for member in members:
            spec = packets[member]
            rows.append((member, offset, spec.size, spec.signed))
            offset += spec.size
        table.append(tuple(rows))
    return tuple(table)


_DECODERS: dict[Model, tuple[_Decoder | None, ...]] = {model: _decoders(model) for model in Model}


class StreamParser:
    """Incremental parser of stream frames; push bytes in any chunking, get each valid frame once.

    After a rejected candidate it rescans from the byte after that candidate's header, so a 19 inside
    data or a frame cut short never hides the valid frame that follows. A frame is emitted only once its
    checksum byte has arrived. ``feed`` never raises on bytes input.

    A stray 19 whose claimed length has not yet arrived holds back the bytes after it until it can be
    judged: at most 258 bytes (22 ms at 115200 baud). With ``expected_ids`` (what a driver should use) a
    stray header is usually rejected at its length byte or its first id, so the hold-back is a few bytes.
    """

    def __init__(
        self,
        model: Model | str,
        expected_ids: Sequence[int] | None = None,
        accept_headerless_checksum: bool = False,
    ) -> None:
        self.model = as_model(model)
        self._sizes = SIZE_TABLE[self.model]
        self._decoders = _DECODERS[self.model]
        self.expected_ids: tuple[int, ...] | None = None
        self._expected_n = -1
        if expected_ids is not None:
            self.expected_ids = tuple(expected_ids)
            for pid in self.expected_ids:
                reply_size(self.model, pid)  # ValueError for an id the model lacks
            self._expected_n = sum(1 + self._sizes[pid] for pid in self.expected_ids)
        self.accept_headerless_checksum = accept_headerless_checksum
        self.stats = ParserStats()
        self._buf = bytearray()
        self._offset = 0  # stream position of _buf[0], for the truncated-frame bookkeeping
        self._reject_ends: list[int] = []  # stream end positions of candidates rejected since the last frame
        # Progress of the id walk over the held candidate (at _buf[0]), so byte-sized feeds stay linear.
        self._walk: tuple[int, int] | None = None

    @property
    def buffered(self) -> int:
        """Bytes held while waiting for the rest of a candidate frame."""
        return len(self._buf)

    def reset(self) -> None:
        """Forget buffered bytes and zero the statistics."""
        self.stats = ParserStats()
        self._buf.clear()
        self._offset = 0
        self._reject_ends.clear()
        self._walk = None

    def flush(self) -> list[StreamFrame]:
        """Declare the end of input: give up on a pending incomplete candidate and rescan what follows it.

        ``feed`` holds back bytes behind a candidate header until the candidate can be judged (at most
        258 bytes); call this when no more bytes will come, e.g. after decoding a finite capture.
        """
        frames: list[StreamFrame] = []
        while self._buf:
            # feed() leaves only an undecided candidate, so the buffer starts with its header.
            rest = bytes(self._buf[1:])
            self._buf.clear()
            self._walk = None
            self._offset += 1
            self.stats.truncated += 1
            self.stats.bytes_skipped += 1
            frames += self.feed(rest)
        return frames

    def feed(self, data: bytes) -> list[StreamFrame]:
        """Consume bytes; return the valid frames completed by them, in order."""
        buf = self._buf
        buf += data
        frames: list[StreamFrame] = []
        stats = self.stats
        sizes = self._sizes
        expected = self.expected_ids
        expected_n = self._expected_n
        length = len(buf)
        pos = 0
        while True:
            i = buf.find(HEADER, pos)
            if i < 0:
                stats.bytes_skipped += length - pos
                pos = length
                break
            stats.bytes_skipped += i - pos
            pos = i
            if i + 1 >= length:
                break  # wait for n
            n = buf[i + 1]
            end_data = i + 2 + n
            verdict = 0  # 0 ok, 1 wait, 2 bad length, 3 unknown id, 4 unexpected ids
            if n == 0:
                verdict = 2  # the firmware never sends an empty frame
            elif expected is not None and n != expected_n:
                verdict = 4
            else:
                resume, self._walk = self._walk, None
                j, k = (i + resume[0], resume[1]) if resume is not None and i == 0 else (i + 2, 0)
                while j < end_data:
                    if j >= length:
                        verdict = 1
                        break
                    pid = buf[j]
                    size = sizes[pid]
                    if size == 0:
                        verdict = 3
                        break
                    if expected is not None and (k >= len(expected) or expected[k] != pid):
                        verdict = 4
                        break
                    k += 1
                    j += 1 + size
                    if j > end_data:
                        verdict = 2
                        break
            if verdict == 0:
                if end_data >= length:
                    self._walk = (j - i, k)
                    break  # wait for the checksum
                raw = bytes(buf[i : end_data + 1])
                total = sum(raw) & 0xFF
                if total == 0 or (self.accept_headerless_checksum and total == HEADER):
                    frames.append(self._emit(raw, self._offset + i))
                    pos = end_data + 1
                    continue
                stats.bad_checksums += 1
            elif verdict == 1:
                self._walk = (j - i, k)
                break  # wait for more ids
            elif verdict == 2:
                stats.bad_lengths += 1
            elif verdict == 3:
                stats.unknown_ids += 1
            else:
                stats.unexpected_ids += 1
            # Rejected: rescan from the byte after this candidate's header. Remember where the candidate
            # claimed to end; spans ending at or before this header can overlap no later frame.
            here = self._offset + i
            ends = self._reject_ends
            if ends:
                ends[:] = [e for e in ends if e > here + 1]
            ends.append(here + n + 3)
            stats.bytes_skipped += 1
            pos = i + 1
        if pos:
            del buf[:pos]
            self._offset += pos
        return frames

    def _emit(self, raw: bytes, start: int) -> StreamFrame:
        """Decode a checked frame starting at stream position ``start``; settle the truncated count."""
        if self._reject_ends:
            self.stats.truncated += sum(1 for end in self._reject_ends if end > start)
            self._reject_ends.clear()
        self.stats.frames += 1
        values: dict[int, int] = {}
        ids: list[int] = []
        decoders = self._decoders
        j, end = 2, len(raw) - 1
        while j < end:
            pid = raw[j]
            ids.append(pid)
            base = j + 1
            for member, offset, size, signed in decoders[pid]:  # type: ignore[union-attr]
                at = base + offset
                values[member] = int.from_bytes(raw[at : at + size], "big", signed=signed)
            j = base + self._sizes[pid]
        return StreamFrame(values, tuple(ids), raw, start)
