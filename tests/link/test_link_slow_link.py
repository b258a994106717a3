"""A slow link (60 ms host-to-robot latency) and USB receive batching (16 ms) under the driver and executive.

Issue 13 item 4: on the Create 1 a latency of 25 ms or more made every run abort with a spurious odometry
jump, and the command echo check's fixed 50 ms window rejected a correct echo over any slow link. The
expected figures below come from the simulator's ground truth, never from the code under test.
"""

from __future__ import annotations

import math

import pytest

from create_vc.driver import Create
from create_vc.driver.motion import drive_direct_command
from create_vc.driver.odometry import Odometry
from create_vc.executive.echo import EchoCheck, in_flight_window
from firmware_protocol.robot_spec import STREAM_PERIOD_S
from tests.executive.test_executive_simruns import ROOT, mission_paths, run_on_sim
from tests.support.sim import open_sim

SLOW = "latency=0.06"
BATCHED = "rx_batch=0.016&low_latency=refuse"
PAPER = ROOT / "missions" / "paper_experiment.yaml"
TWO_BOXES = next(p for p in mission_paths() if "two-boxes" in str(p))  # a Create 2 mission


# --- the echo window -------------------------------------------------------------------------------


def test_the_echo_window_follows_the_round_trip_with_a_floor() -> None:
    assert in_flight_window(None, STREAM_PERIOD_S) == pytest.approx(0.05)  # not measured: the floor
    assert in_flight_window(0.001, STREAM_PERIOD_S) == pytest.approx(0.05)  # a direct link: the floor
    # 77 ms round trip (60 ms out, 16 ms batching): 1.25 x 77 ms + 3 periods of 15 ms = 141 ms.
    assert in_flight_window(0.077, STREAM_PERIOD_S) == pytest.approx(1.25 * 0.077 + 0.045)


def test_a_ramp_over_a_slow_link_echoes_an_older_command_and_that_is_no_fault() -> None:
    """Commands every 15 ms, echoed 90 ms later: five are in flight at once (the old window took two)."""
    echo = EchoCheck(in_flight_window(0.077, STREAM_PERIOD_S))
    sent = [drive_direct_command(0.01 * k, 0.01 * k) for k in range(40)]
    for k, command in enumerate(sent):
        now = k * STREAM_PERIOD_S
        echo.sent(command, now)
        shown = sent[max(k - 6, 0)]  # the robot shows the command of 6 steps (90 ms) ago
        assert echo.check({41: shown.right_mm_s, 42: shown.left_mm_s, 39: 0, 40: 0}, now + 0.001) is None
    old = EchoCheck(0.05)
    faults = []
    for k, command in enumerate(sent):
        now = k * STREAM_PERIOD_S
        old.sent(command, now)
        shown = sent[max(k - 6, 0)]
        faults.append(old.check({41: shown.right_mm_s, 42: shown.left_mm_s, 39: 0, 40: 0}, now + 0.001))
    assert any(f is not None for f in faults)  # the fixed 50 ms window called this correct echo a fault


def test_a_wrong_echo_is_still_a_fault_once_the_window_has_passed() -> None:
    window = in_flight_window(0.077, STREAM_PERIOD_S)
    echo = EchoCheck(window)
    echo.sent(drive_direct_command(0.2, 0.2), 0.0)
    wrong = {41: 380, 42: 120, 39: 0, 40: 0}  # speeds never sent
    t = STREAM_PERIOD_S
    while t <= window:  # inside the window the robot's state may predate the command: not judged
        assert echo.check(wrong, t) is None
        t += STREAM_PERIOD_S
    first = echo.check(wrong, t)
    second = echo.check(wrong, t + STREAM_PERIOD_S)
    assert first is None and second is not None and second.code == "not_obeying"
    assert "sent Drive Direct left 200 right 200" in second.detail


def test_on_a_slow_simulated_link_correct_echoes_pass_and_a_wrong_one_is_caught() -> None:
    """The driver's measured round trip sets the window; the robot's frames are checked as they come."""
    port = open_sim("create2", latency=0.06, rx_batch=0.016, low_latency="refuse")
    with Create(port, warn=lambda _m: None) as robot:
        rtt = robot.link_latency_s
        assert rtt is not None and 0.07 < rtt < 0.085  # 60 ms out + 16 ms batching + bytes
        robot.safe()
        robot.start_stream()
        echo = EchoCheck.for_link(rtt, STREAM_PERIOD_S)
        faults = []
        for k in range(80):  # a ramp: a new command every frame
            frame = robot.read_frame()
            faults.append(echo.check(frame.values, frame.time_s))
            command = robot.drive_direct(0.005 * k, 0.005 * k)
            echo.sent(command, robot.clock.now())
        assert faults == [None] * len(faults)
        # Now the host believes it sent another command than the robot got (a misparse, simulated).
        robot.drive_direct(0.3, 0.1)
        echo.sent(drive_direct_command(0.2, 0.2), robot.clock.now())
        caught = None
        for _ in range(20):
            frame = robot.read_frame()
            caught = caught or echo.check(frame.values, frame.time_s)
        robot.stop()
    assert caught is not None and caught.code == "not_obeying"


# --- the odometry's command delay ------------------------------------------------------------------


def test_a_delayed_command_moves_the_wheel_model_only_after_the_delay() -> None:
    odometry = Odometry("create1", wheel_accel_mps2=1.0, command_delay_s=0.06)
    odometry.command(0.2, 0.2)
    odometry.predict(0.045)
    assert odometry.pose.x_m == 0.0  # 45 ms: the command has not reached the wheels yet
    odometry.predict(0.045)  # 30 ms of ramp at 1 m/s²: 0.5 x 1.0 x 0.03² = 0.45 mm
    assert odometry.pose.x_m == pytest.approx(0.5 * 1.0 * 0.03**2, rel=1e-9)
    odometry.command(0.0, 0.0, immediate=True)  # a stop the robot's own report shows: at once
    before = odometry.pose.x_m
    odometry.predict(0.03)  # decelerating from 30 mm/s at 1 m/s²: 0.45 mm more
    assert odometry.pose.x_m - before == pytest.approx(0.5 * 0.03 * 0.03, rel=1e-9)


def test_the_driver_sets_the_delay_from_the_round_trip_less_the_batching() -> None:
    port = open_sim("create1", latency=0.06, rx_batch=0.016, low_latency="refuse")
    with Create(port, "create1", warn=lambda _m: None) as robot:
        assert robot.link_latency_s is not None
        assert robot.odometry.command_delay_s == pytest.approx(robot.link_latency_s - 0.016)
        assert robot.odometry.command_delay_s == pytest.approx(0.06, abs=0.002)


def test_create1_frames_carry_the_pose_at_their_own_time() -> None:
    """Over a 60 ms link a counter read pauses the stream ~0.2 s; the frames queued meanwhile must not see
    the pose after the read (that was the spurious 'odometry jump')."""
    port = open_sim("create1", latency=0.06)
    with Create(port, "create1") as robot:
        robot.safe()
        robot.start_stream()
        robot.drive_direct(0.3, 0.3)
        previous = None
        worst = 0.0
        while robot.clock.now() < 4.0:
            frame = robot.read_frame()
            assert frame.pose is not None
            if previous is not None:
                dt = max(frame.time_s - previous.time_s, STREAM_PERIOD_S)
                moved = math.hypot(frame.pose[0] - previous.pose[0], frame.pose[1] - previous.pose[1])
                worst = max(worst, moved - 0.3 * dt)
            previous = frame
        robot.stop()
        reads = robot.odometry_reads
    assert reads >= 5  # the counters were read (so the pauses happened)
    assert worst < 0.01  # never more than 1 cm beyond what 0.3 m/s covers between two frames


# --- whole runs ------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize(
    "link", [BATCHED, SLOW, f"{BATCHED}&{SLOW}"], ids=["16ms-batching", "60ms-latency", "both"]
)
@pytest.mark.parametrize(
    ("path", "model", "bound_m"), [(PAPER, "create1", 0.05), (TWO_BOXES, "create2", 0.03)]
)
def test_runs_over_a_real_link_reach_the_goal(link: str, path: object, model: str, bound_m: float) -> None:
    """Both models reach the goal over 16 ms batching and over 60 ms latency, with no spurious stop.

    The bounds are on the simulator's true goal error: the Create 1's sparse truncated reads leave it
    1-2 cm here (tools/bench_link_latency.py: 5-40 mm over every mission; 101-149 mm at 60 ms before the
    command delay), the Create 2's encoders about 1 mm.
    """
    run = run_on_sim(path, link, model=model)  # type: ignore[arg-type]
    assert run.result.exit_code == 0, run.result.message()
    assert run.truth_goal_error() < bound_m
    # The plan (default safety model: 16 ms of link latency) was certified for a shorter round trip than
    # 60 ms: the run says so once; 16 ms batching alone is within it.
    said = [w for w in run.result.warnings if "round trip" in w]
    assert len(said) == (1 if SLOW in link else 0), run.result.warnings


def _wrap(phase_s: float) -> float:
    """A phase difference wrapped into [-period/2, period/2)."""
    return (phase_s + STREAM_PERIOD_S / 2) % STREAM_PERIOD_S - STREAM_PERIOD_S / 2


def _phases(**params: object) -> tuple[float, list[float]]:
    """The driver's tick time after 3 s of a Create 1 stream, and each frame's own (arrival - transmit)."""
    port = open_sim("create1", **params)
    with Create(port, "create1", warn=lambda _m: None, odometry_read_s=0.0) as robot:
        robot.start_stream()
        own = []
        transmit = robot._stream.frame_bytes * 10.0 / robot.baud
        while robot.clock.now() < 3.0:
            frame = robot.read_frame()
            own.append(frame.time_s - transmit)
        tick = robot._stream.tick_s
    assert tick is not None
    return tick, own


def test_the_tick_grid_under_usb_batching_is_the_robots_own() -> None:
    """Batching delays each frame by 0-16 ms, so one frame's arrival says little about the robot's tick;
    the driver keeps the earliest phase, which matches the tick seen on a direct link (the truth there)."""
    direct, direct_own = _phases()
    batched, batched_own = _phases(rx_batch=0.016, low_latency="refuse")
    assert max(abs(_wrap(t - direct_own[0])) for t in direct_own) < 1e-6  # a direct link: exact ticks
    assert max(abs(_wrap(t - direct)) for t in batched_own) > 0.005  # batching really jitters frames
    assert abs(_wrap(batched - direct)) < 0.001
