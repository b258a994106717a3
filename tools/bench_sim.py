"""Benchmark: simulated seconds per wall second of the lockstep createsim:// port.

The client streams a full Create 2 sensor set (libcreate's 30-packet set, 75-byte frames, or group 100,
84-byte frames: both within the 172 bytes that fit in 15 ms at 115200 baud), reads every frame the way
a driver does (one frame per read), and changes its Drive command every 0.3 s. The figure is printed
with and without decoding the frames with firmware_protocol.StreamParser (the decoder is not part of
the simulator, but a real client pays for it).

    .venv/bin/python tools/bench_sim.py [--seconds 120] [--set libcreate|group100]
"""

from __future__ import annotations

import argparse
import math
import time

import serial

import create_vc  # noqa: F401  (registers createsim://)
from firmware_protocol import StreamParser, commands, frame_size

LIBCREATE_C2 = [7, 8, 9, 10, 11, 12, 13, 14, 15, 17, 18, 21, 22, 23, 24, 25, 26, 35,
                43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 58]  # fmt: skip
GOAL_X = 500.0


def run(sim_seconds: float, ids: list[int], decode: bool) -> tuple[float, float, int]:
    """Drive and stream for ``sim_seconds`` of simulated time; return (wall speed-up, CPU speed-up, frames).

    The CPU figure (simulated seconds per second of this process's CPU time) is the one to compare
    on a busy machine; the wall figure is what a test run sees.
    """
    port = serial.serial_for_url("createsim://?model=create2&seed=1&slip=0.01", baudrate=115200, timeout=0.1)
    size = frame_size("create2", ids)
    parser = StreamParser("create2", expected_ids=ids) if decode else None
    port.write(commands.start() + commands.safe() + commands.stream("create2", ids))
    frames = 0
    next_command = 0.0
    k = 0
    wall0, cpu0 = time.perf_counter(), time.process_time()
    while port.clock.now() < sim_seconds:
        if port.clock.now() >= next_command:
            # A slowly varying arc, as an executive tracking a path would send.
            velocity = int(250 + 200 * math.sin(k / 7.0))
            radius = int(800 * math.cos(k / 5.0)) or 1
            port.write(commands.drive(velocity, max(-2000, min(2000, radius))))
            next_command += 0.3
            k += 1
        raw = port.read(size)
        if parser is not None:
            frames += len(parser.feed(raw))
        elif len(raw) == size:
            frames += 1
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    return port.clock.now() / wall, port.clock.now() / cpu, frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=120.0, help="simulated seconds per run")
    parser.add_argument("--set", choices=("libcreate", "group100"), default="libcreate")
    args = parser.parse_args()
    ids = LIBCREATE_C2 if args.set == "libcreate" else [100]
    run(2.0, ids, decode=False)  # warm up imports and caches
    for decode in (False, True):
        speedup, cpu_speedup, frames = run(args.seconds, ids, decode)
        label = "with StreamParser decoding" if decode else "simulator + port only     "
        print(
            f"bench_sim: create2 {args.set} stream ({frame_size('create2', ids)}-byte frames), "
            "Drive every 0.3 s, "
            f"{label}: {speedup:6.0f}x real time (wall), {cpu_speedup:6.0f}x per CPU second "
            f"({frames} frames in {args.seconds:g} s simulated)"
        )


if __name__ == "__main__":
    main()
