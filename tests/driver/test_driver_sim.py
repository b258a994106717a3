"""The driver against the simulated robot (lockstep createsim:// ports): modes, bytes, stream, lifecycle."""

from __future__ import annotations

import math
from typing import Any

import pytest
import serial

from create_vc.driver import ConnectionLost, Create, ModeError, NoAnswer, StreamStalled
from create_vc.errors import DeviceError, InputError
from firmware_protocol.models import Mode


def sim_port(model: str = "create2", **params: object) -> Any:
    query = "&".join(f"{key}={value}" for key, value in {"model": model, **params}.items())
    return serial.serial_for_url(f"createsim://?{query}")


def record_writes(port: Any) -> list[bytes]:
    """Wrap the port's write so the test sees every byte the driver sends."""
    log: list[bytes] = []
    original = port.write

    def write(data: bytes) -> int | None:
        log.append(bytes(data))
        return original(data)

    port.write = write
    return log


@pytest.mark.parametrize("model", ["create1", "create2"])
def test_connect_and_modes(model: str) -> None:
    port = sim_port(model)
    sim = port.sim
    with Create(port, model=model) as robot:
        assert robot.mode() is Mode.PASSIVE and sim.mode == 1
        robot.safe()
        assert robot.mode() is Mode.SAFE and sim.mode == 2
        robot.full()
        assert robot.mode() is Mode.FULL and sim.mode == 3
        robot.passive()
        assert sim.mode == 1
        robot.full()
    assert sim.mode == 1  # close leaves it in Passive
    assert robot.mode_offset == 0


def test_off_by_one_mode_reports_are_detected_and_corrected() -> None:
    port = sim_port("create2", mode_offset=1)
    with Create(port) as robot:
        assert robot.mode_offset == 1  # Start -> raw 2 twice in a row latches the correction
        assert robot.mode() is Mode.PASSIVE
        robot.safe()
        assert robot.mode() is Mode.SAFE
        robot.full()
        assert robot.mode() is Mode.FULL and port.sim.mode == 3


def test_off_by_one_without_the_workaround_is_a_mode_error() -> None:
    port = sim_port("create2", mode_offset=1)
    with pytest.raises(ModeError, match="Safe.*expected Passive"):
        Create(port, mode_report_workaround=False).connect()


def test_forced_workaround_reads_four_as_full() -> None:
    with Create(sim_port("create2", mode_offset=1), mode_report_workaround=True) as robot:
        robot.full()
        assert robot.mode() is Mode.FULL


def test_safe_refused_with_a_wheel_dropped_is_a_mode_error() -> None:
    port = sim_port("create2", wheel_drop_at=0.0)
    with Create(port) as robot:
        with pytest.raises(ModeError, match="expected Safe.*wheel"):
            robot.safe()


def test_wrong_baud_gives_no_answer() -> None:
    with pytest.raises(NoAnswer, match="57600 baud"):
        with Create(sim_port("create2"), baud=57600):
            pass


def test_drive_bytes_including_special_radii() -> None:
    port = sim_port("create2")
    log = record_writes(port)
    with Create(port) as robot:
        robot.safe()
        log.clear()
        sent = [
            robot.drive(-0.3, math.inf),
            robot.spin(-0.041),
            robot.spin(0.1),
            robot.drive(0.2, 5.0),
            robot.drive(0.2, -0.5),
            robot.drive_direct(-0.1, 0.25),
            robot.stop(),
        ]
        assert log == [
            bytes([137, 254, 212, 128, 0]),
            bytes([137, 0, 41, 255, 255]),
            bytes([137, 0, 100, 0, 1]),
            bytes([137, 0, 200, 7, 208]),
            bytes([137, 0, 200, 254, 12]),
            bytes([145, 0, 250, 255, 156]),
            bytes([145, 0, 0, 0, 0]),
        ]
        assert [cmd.encode() for cmd in sent] == log
        assert sent[3].clamped and sent[3].radius_mm == 2000


def test_drive_moves_the_simulated_wheels() -> None:
    port = sim_port("create1")  # no 28.5 mm/s speed steps on Create 1
    sim = port.sim
    with Create(port, model="create1") as robot:
        robot.safe()
        robot.drive(0.2, math.inf)
        robot.clock.sleep(0.5)
        assert sim.truth.left_mps == pytest.approx(0.2) and sim.truth.right_mps == pytest.approx(0.2)
        robot.spin(0.1)
        robot.clock.sleep(0.5)
        assert sim.truth.left_mps == pytest.approx(-0.1) and sim.truth.right_mps == pytest.approx(0.1)
        robot.drive(0.2, 1.0)  # arc to the left: right wheel faster, mean 0.2
        robot.clock.sleep(0.5)
        truth = sim.truth
        assert (truth.left_mps + truth.right_mps) / 2 == pytest.approx(0.2)
        assert truth.right_mps - truth.left_mps == pytest.approx(0.2 * 0.258 / 1.0)


def test_one_shot_reads_while_streaming_lose_no_frame() -> None:
    port = sim_port("create2")
    sim = port.sim
    with Create(port) as robot:
        everything = robot.read_all()
        assert set(everything) == set(range(7, 59)) and everything[35] == 1
        robot.start_stream()
        frames = [robot.read_frame() for _ in range(5)]
        for _ in range(5):
            assert robot.query([35, 7]) == {35: 1, 7: 0}
            assert robot.read_sensors(22)[22] > 0
            frames += [robot.read_frame() for _ in range(3)]
        robot.stop_stream()
        robot.clock.sleep(0.05)
        sent = sim.stats.frames
        # Every frame the robot sent was delivered or is one of the last in flight when the stream stopped.
        assert robot.stream_stats.frames >= sent - 2
        assert robot.stream_stats.corrupt_frames == 0
        times = [frame.time_s for frame in frames]
        assert times == sorted(times)


def test_stream_frames_carry_the_default_packets() -> None:
    with Create(sim_port("create1"), model="create1") as robot:
        robot.start_stream()
        frame = robot.read_frame()
        # Create 1 streams no distance/angle: they are queried every ~0.5 s instead (create.py).
        assert set(frame.values) == {7, 9, 10, 11, 12, 22, 23, 24, 25, 26, 35, 39, 40, 41, 42}
        assert frame.mode is Mode.PASSIVE and not frame.cliff and not frame.wheel_drop
        assert not frame.bumps.any_bump


def test_stream_that_does_not_fit_the_baud_is_refused() -> None:
    with Create(sim_port("create2")) as robot:
        with pytest.raises(InputError, match="172"):
            robot.start_stream(list(range(7, 59)) + [100])


def test_garbage_text_between_frames_loses_no_clean_frame() -> None:
    port = sim_port("create2", text_every=0.05, seed=3)
    sim = port.sim
    with Create(port) as robot:
        robot.start_stream()
        for _ in range(200):
            robot.read_frame()
        sent = sim.stats.frames
        assert sim.stats.text_lines >= 30
        assert robot.stream_stats.bytes_skipped > 0
        assert robot.stream_stats.frames >= sent - 1  # at most the frame still on the wire


def test_corrupted_bytes_lose_only_the_frames_they_hit() -> None:
    port = sim_port("create2", corrupt_rate=0.002, text_every=0.1, seed=7)
    sim = port.sim
    with Create(port) as robot:
        robot.start_stream()
        got = 0
        while robot.clock.now() < 6.0:
            try:
                robot.read_frame()
                got += 1
            except StreamStalled:
                pass  # two frames in a row hit: allowed, the next call waits again
        sent, hit = sim.stats.frames, sim.out_faults.corrupted
        assert hit > 5
        assert got >= sent - hit - 1
        assert robot.stream_stats.corrupt_frames >= 1
        assert robot.stream_stats.frames == got


def test_stalled_stream_raises_within_three_periods() -> None:
    port = sim_port("create2", stop_stream_at=0.5)
    with Create(port) as robot:
        robot.start_stream()
        last = None
        with pytest.raises(StreamStalled, match="45 ms"):
            while True:
                last = robot.read_frame()
        assert last is not None
        assert robot.clock.now() - last.time_s <= 0.045 + 1e-9
        assert robot.clock.now() < 0.5 + 0.045 + 0.015


def test_disconnect_raises_connection_lost_within_three_periods() -> None:
    port = sim_port("create2", disconnect_at=0.5)
    sim = port.sim
    robot = Create(port)
    robot.connect()
    robot.start_stream()
    last = None
    with pytest.raises(ConnectionLost, match="disconnected"):
        while True:
            last = robot.read_frame()
    assert last is not None
    assert robot.clock.now() - last.time_s <= 0.045
    assert robot.clock.now() <= 0.5 + 0.045
    robot.close()  # must not raise on a dead port
    robot.close()
    assert sim.disconnected


def test_ctrl_c_during_a_drive_stops_the_wheels_and_leaves_passive() -> None:
    port = sim_port("create2")
    sim = port.sim
    with pytest.raises(KeyboardInterrupt):
        with Create(port) as robot:
            robot.full()
            robot.start_stream()
            robot.drive(0.3, 1.5)
            for _ in range(40):
                robot.read_frame()
            assert sim.truth.left_mps > 0.1
            raise KeyboardInterrupt
    sim.clock.sleep(0.5)  # the motors ramp down at their acceleration limit
    truth = sim.truth
    assert truth.left_mps == 0.0 and truth.right_mps == 0.0
    assert sim.mode == 1


def test_exception_exit_also_stops(tmp_path: object) -> None:
    port = sim_port("create1")
    sim = port.sim
    with pytest.raises(RuntimeError):
        with Create(port, model="create1") as robot:
            robot.safe()
            robot.drive_direct(0.2, 0.3)
            robot.clock.sleep(0.3)
            raise RuntimeError("boom")
    sim.clock.sleep(0.5)  # the motors ramp down at their acceleration limit
    assert sim.truth.left_mps == 0.0 and sim.truth.right_mps == 0.0 and sim.mode == 1


def test_slow_link_one_shot_reads_and_stream_start_still_work() -> None:
    # 40 ms command latency (a sluggish USB adapter): more than two stream periods.
    port = sim_port("create2", latency=0.04)
    sim = port.sim
    with Create(port) as robot:
        robot.start_stream()
        robot.read_frame()  # the first frame may come late without counting as a stall
        for _ in range(5):
            for _ in range(4):
                robot.read_frame()
            assert robot.query([35]) == {35: 1}
        robot.stop_stream()
        robot.clock.sleep(0.2)
        assert robot.stream_stats.frames >= sim.stats.frames - 3
        assert robot.stream_stats.corrupt_frames == 0


def test_read_frame_needs_a_stream_and_an_open_port() -> None:
    robot = Create(sim_port("create2"))
    robot.connect()
    with pytest.raises(RuntimeError, match="start_stream"):
        robot.read_frame()
    robot.close()
    with pytest.raises(DeviceError, match="closed"):
        robot.read_frame()


@pytest.mark.parametrize(("model", "slot"), [("create1", 15), ("create2", 3)])
def test_leds_songs_and_beep(model: str, slot: int) -> None:
    port = sim_port(model)
    log = record_writes(port)
    with Create(port, model=model) as robot:
        robot.safe()
        log.clear()
        if model == "create1":
            robot.leds(play=True, advance=True, power_color=255, power_intensity=128)
            assert log[-1] == bytes([139, 0b1010, 255, 128])
        else:
            robot.leds(dock=True, check_robot=True, power_color=0, power_intensity=255)
            assert log[-1] == bytes([139, 0b1100, 0, 255])
        with pytest.raises(ValueError, match="no LED"):
            robot.leds(turbo=True)
        robot.define_song(0, [(60, 0.25), (64, 0.5), (0, 1 / 64)])
        assert log[-1] == bytes([140, 0, 3, 60, 16, 64, 32, 0, 1])
        with pytest.raises(ValueError, match="duration"):
            robot.define_song(0, [(60, 5.0)])
        robot.beep()
        assert log[-2:] == [bytes([140, slot, 1, 72, 8]), bytes([141, slot])]
        robot.clock.sleep(0.05)
        assert robot.query([36, 37]) == {36: slot, 37: 1}  # the robot is playing the beep


@pytest.mark.parametrize(
    "model, velocity, right, left",
    [
        # Create 2, axle 235: 500 / (1 + 117.5/300) = 359.3 -> 359 mm/s; the firmware then asks right
        # 359 * 417.5/300 = 499.6 and left 359 * 182.5/300 = 218.4 (packets 41/42 truncate: 499, 218).
        ("create2", 359, 499, 218),
        # Create 1, axle 258: 500 / (1 + 129/300) = 349.7 -> 349; right 349 * 429/300 = 499.1, left 198.9.
        ("create1", 349, 499, 198),
    ],
)
def test_drive_lowers_a_tight_arc_to_fit_the_outer_wheel_on_the_models_axle(
    model: str, velocity: int, right: int, left: int
) -> None:
    with Create(sim_port(model), model=model) as robot:
        robot.safe()
        cmd = robot.drive(0.5, 0.3)  # asks 0.5 * 1.39 = 0.70 m/s of the outer wheel
        assert (cmd.velocity_mm_s, cmd.radius_mm, cmd.clamped) == (velocity, 300, True)
        values = robot.query([39, 40, 41, 42])
    assert (values[39], values[40], values[41], values[42]) == (velocity, 300, right, left)
