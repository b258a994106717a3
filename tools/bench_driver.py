"""Benchmark of the OI driver against the simulator; prints its figures (no pass/fail).

    .venv/bin/python tools/bench_driver.py [--pty]

- lockstep throughput: wall time to read 60 s of simulated stream (4000 frames) with odometry;
- one-shot read cost while streaming, in simulated time (pause, drain, query, resume);
- stall and disconnect detection delay after the last valid frame, in simulated time;
- with --pty: frame spacing and query round trip over a real pty served by `create-vc sim`.
"""

from __future__ import annotations

import argparse
import signal
import statistics
import subprocess
import sys
import time

import serial

from create_vc.driver import ConnectionLost, Create, StreamStalled


def lockstep_throughput() -> None:
    with Create(serial.serial_for_url("createsim://?model=create2")) as robot:
        robot.full()
        robot.start_stream()
        robot.drive(0.3, 1.0)
        t0 = time.perf_counter()
        frames = 0
        while robot.clock.now() < 60.0:
            robot.read_frame()
            frames += 1
        wall = time.perf_counter() - t0
    print(f"lockstep: {frames} frames (60 s simulated) in {wall:.2f} s wall = {frames / wall:,.0f} frames/s")


def query_cost() -> None:
    with Create(serial.serial_for_url("createsim://?model=create2")) as robot:
        robot.start_stream()
        robot.read_frame()
        costs = []
        for _ in range(50):
            robot.read_frame()
            t = robot.clock.now()
            robot.query([35, 22])
            costs.append(robot.clock.now() - t)
        lost = robot.stream_stats
    print(
        f"one-shot read while streaming: mean {1000 * statistics.mean(costs):.1f} ms, "
        f"max {1000 * max(costs):.1f} ms simulated; frames {lost.frames}, corrupt {lost.corrupt_frames}"
    )


def detection_delay() -> None:
    for fault in ("stop_stream_at=1.0", "disconnect_at=1.0"):
        with Create(serial.serial_for_url(f"createsim://?model=create2&{fault}")) as robot:
            robot.start_stream()
            last = robot.read_frame()
            try:
                while True:
                    last = robot.read_frame()
            except (StreamStalled, ConnectionLost) as error:
                delay = robot.clock.now() - last.time_s
                print(f"{fault}: {type(error).__name__} {1000 * delay:.1f} ms after the last valid frame")


def pty_figures() -> None:
    server = subprocess.Popen([sys.executable, "-m", "create_vc", "sim"], stdout=subprocess.PIPE, text=True)
    try:
        assert server.stdout is not None
        path = server.stdout.readline().strip()
        with Create(path) as robot:
            robot.start_stream()
            times = [robot.read_frame().time_s for _ in range(200)]
            gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
            rtts = []
            for _ in range(20):
                t = time.monotonic()
                robot.query([35])
                rtts.append(time.monotonic() - t)
        print(
            f"pty: frame spacing mean {1000 * statistics.mean(gaps):.1f} ms, max {1000 * max(gaps):.1f} ms; "
            f"one-shot read while streaming mean {1000 * statistics.mean(rtts):.1f} ms, "
            f"max {1000 * max(rtts):.1f} ms"
        )
    finally:
        server.send_signal(signal.SIGINT)
        server.wait(timeout=10)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pty", action="store_true", help="also measure over a pty (realtime, ~5 s)")
    args = parser.parse_args()
    lockstep_throughput()
    query_cost()
    detection_delay()
    if args.pty:
        pty_figures()


if __name__ == "__main__":
    main()
