"""Throughput of the stream-frame parser on a long mixed byte stream, as a multiple of the line rate.

The stream: frames of libcreate's Create 2 packet set (75 bytes each), with random garbage (including
stray 0x13 bytes), firmware text lines and frames cut short mixed in. It is fed in serial-read-sized
chunks, with and without the expected id list. The goal is at least 50x the 115200-baud line rate
(11,520 bytes/s at 10 bits per byte).

Run: .venv/bin/python tools/bench_protocol.py [--megabytes 2] [--chunks 1,64,4096]
"""

from __future__ import annotations

import argparse
import random
import time

from firmware_protocol import Model, StreamParser, encode_frame_from, expand, packet_table

LINE_RATE_BPS = 115200 / 10  # bytes per second on the wire, 8N1
LIBCREATE_C2 = [7, 8, 9, 10, 11, 12, 13, 14, 15, 17, 18, 21, 22, 23, 24, 25, 26, 35, 43, 44, 45, 46, 47, 48,
                49, 50, 51, 52, 53, 58]  # fmt: skip
TEXT = [b"bat:   min 0  sec 12  mV 16123  mA -150  tenths-deg 250  mAH 2300  state 5\r\n", b"Soft reset!\n"]


def build_stream(megabytes: float, seed: int = 1) -> tuple[bytes, int]:
    """A reproducible mixed stream and the number of valid frames planted in it."""
    rng = random.Random(seed)
    model = Model.CREATE2
    specs = packet_table(model)
    parts: list[bytes] = []
    size, frames = 0, 0
    while size < megabytes * 1e6:
        roll = rng.random()
        if roll < 0.90:
            values = {
                m: rng.randint(specs[m].minimum, specs[m].maximum)
                for pid in LIBCREATE_C2
                for m in expand(model, pid)
            }
            part = encode_frame_from(model, LIBCREATE_C2, values)
            frames += 1
        elif roll < 0.95:
            part = bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 40)))
        elif roll < 0.98:
            part = rng.choice(TEXT)
        else:
            values = {m: 0 for pid in LIBCREATE_C2 for m in expand(model, pid)}
            part = encode_frame_from(model, LIBCREATE_C2, values)[: rng.randint(1, 74)]
        parts.append(part)
        size += len(part)
    return b"".join(parts), frames


def run(data: bytes, chunk: int, expected: bool) -> tuple[float, StreamParser, int]:
    """Seconds to parse ``data`` in ``chunk``-byte feeds, the parser, and the frames it emitted."""
    parser = StreamParser(Model.CREATE2, expected_ids=LIBCREATE_C2 if expected else None)
    count = 0
    start = time.perf_counter()
    for at in range(0, len(data), chunk):
        count += len(parser.feed(data[at : at + chunk]))
    count += len(parser.flush())
    return time.perf_counter() - start, parser, count


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--megabytes", type=float, default=2.0, help="size of the mixed stream (default 2)")
    ap.add_argument("--chunks", default="1,64,4096", help="bytes per feed, comma-separated")
    args = ap.parse_args()
    chunks = sorted({int(c) for c in args.chunks.split(",")})
    data, planted = build_stream(args.megabytes)
    print(f"stream: {len(data):,} bytes, {planted:,} valid frames of 75 bytes")
    for expected in (False, True):
        for chunk in chunks:
            seconds, parser, count = run(data, chunk, expected)
            rate = len(data) / seconds
            label = "expected ids" if expected else "any ids     "
            print(
                f"{label} chunk {chunk:5d}: {rate / 1e6:6.2f} MB/s = {rate / LINE_RATE_BPS:6.1f}x "
                f"the 115200-baud line rate; frames {count:,}/{planted:,}; {parser.stats.as_dict()}"
            )


if __name__ == "__main__":
    main()
