"""Pure odometry: encoder wrap both ways, arc integration, Create 1 truncation reconciliation."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.driver.odometry import Odometry, Pose2D, advance, reconcile_truncated
from firmware_protocol.models import geometry

MM_PER_COUNT = geometry("create2").mm_per_count
assert MM_PER_COUNT is not None


def _as_signed(count: int) -> int:
    return ((count + 0x8000) & 0xFFFF) - 0x8000


def test_forward_wrap_of_encoders() -> None:
    # docs/oi_notes.md §6: 65530 -> 10 is +16 counts (libcreate's formula gives 17).
    odo = Odometry("create2")
    odo.update({43: _as_signed(65530), 44: _as_signed(65530)}, 0.015)
    odo.update({43: 10, 44: 10}, 0.015)
    assert odo.pose.x_m == pytest.approx(16 * MM_PER_COUNT / 1000.0)
    assert odo.pose.heading_rad == 0.0


def test_backward_wrap_of_encoders_unsigned_readings() -> None:
    # 10 -> 65530 is -16 counts (libcreate's formula gives +65521); readings may come unsigned too.
    odo = Odometry("create2")
    odo.update({43: 10, 44: 10}, 0.015)
    odo.update({43: 65530, 44: 65530}, 0.015)
    assert odo.pose.x_m == pytest.approx(-16 * MM_PER_COUNT / 1000.0)


@settings(max_examples=200, deadline=None)
@given(start=st.integers(0, 0xFFFF), steps=st.lists(st.integers(-300, 300), min_size=1, max_size=60))
def test_encoder_integration_matches_true_count_across_wraps(start: int, steps: list[int]) -> None:
    """Straight driving in any step pattern: the position is the true total count, whatever the wraps."""
    odo = Odometry("create2")
    count = start
    odo.update({43: _as_signed(count), 44: _as_signed(count)}, 0.015)
    for step in steps:
        count += step
        odo.update({43: _as_signed(count), 44: _as_signed(count)}, 0.015)
    assert odo.pose.x_m == pytest.approx((count - start) * MM_PER_COUNT / 1000.0, abs=1e-9)


def test_first_encoder_frame_is_only_a_baseline() -> None:
    odo = Odometry("create2")
    assert odo.update({43: 12345, 44: -20000}, 0.0) == Pose2D(0.0, 0.0, 0.0)


def test_spin_in_place_from_encoders_and_wheel_base_calibration() -> None:
    odo = Odometry("create2", wheel_base_m=0.235)
    # Quarter turn CCW: each wheel travels b*pi/4.
    counts = round(0.235 * math.pi / 4 / (MM_PER_COUNT / 1000.0))
    odo.update({43: 0, 44: 0}, 0.015)
    odo.update({43: -counts, 44: counts}, 0.5)
    assert odo.pose.heading_rad == pytest.approx(math.pi / 2, abs=2e-3)
    assert math.hypot(odo.pose.x_m, odo.pose.y_m) < 1e-9
    assert odo.velocity.omega_radps == pytest.approx(math.pi / 2 / 0.5, abs=5e-3)


def test_scale_factors_multiply_each_wheel() -> None:
    odo = Odometry("create2", left_scale=1.1, right_scale=1.1)
    odo.update({43: 0, 44: 0}, 0.0)
    odo.update({43: 1000, 44: 1000}, 1.0)
    assert odo.pose.x_m == pytest.approx(1.1 * 1000 * MM_PER_COUNT / 1000.0)


def test_arc_integration_is_exact() -> None:
    # Quarter circle of radius 1 m to the left from the origin facing +x ends at (1, 1) facing +y.
    pose = advance(Pose2D(0.0, 0.0, 0.0), math.pi / 2, math.pi / 2)
    assert pose.x_m == pytest.approx(1.0) and pose.y_m == pytest.approx(1.0)
    assert pose.heading_rad == pytest.approx(math.pi / 2)
    # Heading stays wrapped into (-pi, pi].
    assert advance(Pose2D(0, 0, 3.0), 0.0, 1.0).heading_rad == pytest.approx(4.0 - math.tau)


def test_reconcile_truncated_intervals() -> None:
    assert reconcile_truncated(0, 0.4) == 0.4
    assert reconcile_truncated(0, 3.0) == 1.0  # a report of 0 allows at most one unit either way
    assert reconcile_truncated(0, -3.0) == -1.0
    assert reconcile_truncated(2, 0.5) == 2.0
    assert reconcile_truncated(2, 2.7) == 2.7
    assert reconcile_truncated(2, 9.0) == 3.0
    assert reconcile_truncated(-2, -2.7) == -2.7
    assert reconcile_truncated(-2, 5.0) == -2.0


@settings(max_examples=300, deadline=None)
@given(truth=st.floats(-50.0, 50.0), error=st.floats(-5.0, 5.0))
def test_reconciled_increment_never_worse_than_report_or_prediction(truth: float, error: float) -> None:
    reported = math.trunc(truth)
    estimate = reconcile_truncated(reported, truth + error)
    width = 2.0 if reported == 0 else 1.0  # a 0 report allows (-1, 1)
    assert abs(estimate - truth) <= min(abs(error), width) + 1e-9


def _create1_slow_turn(odo: Odometry, omega_radps: float, seconds: float, dt: float = 0.015) -> float:
    """Feed a Create 1 odometry with reports truncated and remainder dropped, as the firmware does."""
    base = odo.wheel_base_m
    left, right = -omega_radps * base / 2, omega_radps * base / 2
    odo.command(left, right)
    truth = 0.0
    for _ in range(round(seconds / dt)):
        step_deg = math.degrees(omega_radps * dt)
        truth += step_deg
        odo.update({19: 0, 20: math.trunc(step_deg)}, dt)
    return math.radians(truth)


def test_create1_slow_turn_is_not_lost_to_truncation() -> None:
    # 20 deg/s at 15 ms reads is 0.3 deg per read: the raw reports are all 0.
    odo = Odometry("create1")
    truth = _create1_slow_turn(odo, math.radians(20.0), 4.5)
    assert truth == pytest.approx(math.radians(90.0), abs=1e-6)
    # The remaining error is the prediction's ramp-up (this synthetic robot turns at full rate at once).
    assert odo.pose.heading_rad == pytest.approx(truth, abs=math.radians(1.0))
    # Taking these dropped-remainder reports for firmware that keeps the remainder loses the turn: the
    # estimate cannot pass the first unit the reports never confirm.
    raw = Odometry("create1", truncation="keep")
    _create1_slow_turn(raw, math.radians(20.0), 4.5)
    assert abs(raw.pose.heading_rad) <= math.radians(1.0) + 1e-9


def test_create1_without_a_command_uses_reports_as_they_are() -> None:
    odo = Odometry("create1")
    odo.update({19: 10, 20: 0}, 0.015)
    assert odo.pose.x_m == pytest.approx(0.010)


def test_frames_without_odometry_packets_change_nothing() -> None:
    odo = Odometry("create2")
    assert odo.update({7: 0, 35: 2}, 0.015) == Pose2D(0.0, 0.0, 0.0)
    assert not Odometry.uses({43: 1}) and Odometry.uses({43: 1, 44: 2}) and Odometry.uses({19: 0, 20: 0})


def test_reset_and_bad_parameters() -> None:
    odo = Odometry("create2")
    odo.update({43: 0, 44: 0}, 0.0)
    odo.update({43: 100, 44: 100}, 0.1)
    odo.reset(Pose2D(1.0, 2.0, 0.5))
    assert odo.pose == Pose2D(1.0, 2.0, 0.5) and odo.velocity.v_mps == 0.0
    odo.update({43: 5000, 44: 5000}, 0.1)  # after a reset the next frame is a new baseline
    assert odo.pose == Pose2D(1.0, 2.0, 0.5)
    with pytest.raises(ValueError):
        Odometry("create2", wheel_base_m=0.0)
    with pytest.raises(ValueError):
        Odometry("create2", left_scale=-1.0)
    with pytest.raises(ValueError):
        Odometry("create3")


def test_counts_up_under_a_zero_command_are_read_as_the_wheel_coasting_backward() -> None:
    """Encoders count in the commanded direction (up for 0), so a stop from reverse must not add distance."""
    odo = Odometry("create2")
    odo.command(-0.3, -0.3)
    count = 0
    odo.update({43: count, 44: count}, 0.015)
    for _ in range(10):  # reversing at 0.3 m/s: ~10 counts per frame, counting down
        count -= 10
        odo.update({43: count, 44: count}, 0.015)
    odo.command(0.0, 0.0)
    for step in (7, 4, 2, 1, 0, 0):  # coasting to a stop: the firmware now counts *up*
        count += step
        odo.update({43: count, 44: count}, 0.015)
    assert odo.pose.x_m == pytest.approx(-(100 + 14) * MM_PER_COUNT / 1000.0)


def _reversing_wheel(odo: Odometry, true_accel: float, tell_commands: bool = True) -> float:
    """Drive forward at 0.3 m/s, then command -0.3 m/s; the firmware counts in the commanded direction.

    Returns the true signed travel; the wheel really ramps at ``true_accel``.
    """
    dt, m_per_count = 0.015, MM_PER_COUNT / 1000.0
    speed, truth, counted = 0.0, 0.0, 0.0
    odo.update({43: 0, 44: 0}, dt)
    for command in [0.3] * 30 + [-0.3] * 40:
        if tell_commands:
            odo.command(command, command)
        before = speed
        speed += max(-true_accel * dt, min(true_accel * dt, command - speed))
        travel = (before + speed) / 2 * dt
        truth += travel
        counted += math.copysign(abs(travel), command) / m_per_count
        count = math.floor(counted)
        odo.update({43: count, 44: count}, dt)
    return truth


@pytest.mark.parametrize("true_accel", [1.5, 1.0, 2.5])
def test_reversal_keeps_the_old_direction_until_the_wheel_passes_zero(true_accel: float) -> None:
    odo = Odometry("create2", wheel_accel_mps2=1.5)
    truth = _reversing_wheel(odo, true_accel)
    naive = Odometry("create2")  # never told the commands: counts taken as they come
    _reversing_wheel(naive, true_accel, tell_commands=False)
    naive_error = abs(naive.pose.x_m - truth)
    assert naive_error > 0.03  # the firmware's counting really misleads a plain difference
    tolerance = 0.002 if true_accel == 1.5 else 0.02  # a wrong ramp guess errs only near zero speed
    assert odo.pose.x_m == pytest.approx(truth, abs=tolerance)


# --- Create 1 sparse reads (predict between reads, reconcile at a read) -------------------------------


class _SlowTurnRobot:
    """A synthetic Create 1 driving straight while its left wheel runs ``gain`` times the command.

    Its counters accumulate the true motion; a read returns them truncated toward zero and drops
    (or keeps) the fraction, like the firmware.
    """

    def __init__(self, odo: Odometry, gain: float, keep: bool = False, speed: float = 0.3) -> None:
        self.odo, self.gain, self.keep, self.speed = odo, gain, keep, speed
        self.heading_deg = 0.0
        self.truth = Pose2D(0.0, 0.0, 0.0)
        self._counter = [0.0, 0.0]
        odo.command(speed, speed)

    def run(
        self, seconds: float, read_every: int, angle_every: int, dt: float = 0.015, vary: bool = False
    ) -> None:
        """``vary``: the angle intervals spread over 0.75..1.25 of ``angle_every`` as the driver's do
        (create1_counters.py), so the dropped fractions differ from read to read."""
        base = self.odo.wheel_base_m
        phase, next_angle = 0.0, angle_every
        for frame in range(1, round(seconds / dt) + 1):
            left, right = self.speed * self.gain * dt, self.speed * dt
            turn = math.degrees((right - left) / base)
            self.heading_deg += turn
            self.truth = advance(self.truth, (left + right) / 2, math.radians(turn))
            self._counter[0] += (left + right) / 2 * 1000.0
            self._counter[1] += turn
            report: dict[int, int] = {}
            if frame % read_every == 0:
                report[19] = self._read(0)
            if (frame >= next_angle) if vary else (frame % angle_every == 0):
                report[20] = self._read(1)
                phase = (phase + 0.6180339887498949) % 1.0
                next_angle = frame + round(angle_every * (0.75 + 0.5 * phase))
            if report:
                self.odo.update(report, dt)
            else:
                self.odo.predict(dt)

    def _read(self, channel: int) -> int:
        value = math.trunc(self._counter[channel])
        self._counter[channel] = self._counter[channel] - value if self.keep else 0.0
        return value


def test_create1_sparse_reads_see_the_turn_that_frame_reads_lose() -> None:
    wheel_accel_mps2 = 1e9  # the synthetic robot is at speed at once
    sparse = Odometry("create1", wheel_accel_mps2=wheel_accel_mps2)
    robot = _SlowTurnRobot(sparse, gain=1.03)
    robot.run(20.0, read_every=33, angle_every=200, vary=True)
    assert robot.heading_deg < -35.0  # the mismatch really turned the robot
    # Within 1.5 deg and 8 cm after 20 s (6 m): the first angle read (3 s of unknown drift) costs up to
    # one degree; the heading revision after learning cannot move the positions already passed.
    assert math.degrees(sparse.pose.heading_rad) == pytest.approx(robot.heading_deg, abs=1.5)
    assert (
        math.hypot(sparse.pose.x_m - robot.truth.x_m, sparse.pose.y_m - robot.truth.y_m) < 0.08
    )  # over 4.4-6 m of travel
    left, right = sparse.wheel_gains
    assert left / right == pytest.approx(1.03, abs=0.003)
    every_frame = Odometry("create1", wheel_accel_mps2=wheel_accel_mps2)
    control = _SlowTurnRobot(every_frame, gain=1.03)
    control.run(20.0, read_every=1, angle_every=1)
    assert abs(math.degrees(every_frame.pose.heading_rad)) < 1.0  # 0.03 deg per frame: all reads 0


@pytest.mark.parametrize("keep", [False, True])
def test_create1_sparse_reads_with_either_remainder_rule(keep: bool) -> None:
    odo = Odometry("create1", truncation="keep" if keep else "drop", wheel_accel_mps2=1e9)
    robot = _SlowTurnRobot(odo, gain=0.97, keep=keep)
    robot.run(15.0, read_every=33, angle_every=150)
    assert math.degrees(odo.pose.heading_rad) == pytest.approx(robot.heading_deg, abs=1.5)
    assert (
        math.hypot(odo.pose.x_m - robot.truth.x_m, odo.pose.y_m - robot.truth.y_m) < 0.08
    )  # over 4.4-6 m of travel


@settings(max_examples=200, deadline=None)
@given(
    truth_deg=st.floats(-40.0, 40.0),
    commanded_deg=st.floats(-40.0, 40.0),
    steps=st.integers(1, 200),
)
def test_one_read_bounds_the_interval_whatever_the_prediction(
    truth_deg: float, commanded_deg: float, steps: int
) -> None:
    """A read puts the interval's turn within one degree of the truth (two for a 0 report), and the
    heading it ends with is the reconciled estimate whatever the prediction said."""
    odo = Odometry("create1", wheel_accel_mps2=1e9)
    base, dt = odo.wheel_base_m, 0.015
    omega = math.radians(commanded_deg) / (steps * dt)
    odo.command(-omega * base / 2, omega * base / 2)
    for _ in range(steps - 1):
        odo.predict(dt)
    odo.update({19: 0, 20: math.trunc(truth_deg)}, dt)
    width = 2.0 if math.trunc(truth_deg) == 0 else 1.0
    assert abs(math.degrees(odo.pose.heading_rad) - truth_deg) <= width + 1e-6


def test_a_lost_read_keeps_the_prediction_and_the_next_interval_starts_fresh() -> None:
    odo = Odometry("create1", wheel_accel_mps2=1e9)
    odo.command(0.2, 0.2)
    for _ in range(10):
        odo.predict(0.015)
    odo.skip_read(0.015)
    predicted = 0.2 * (0.165 - 0.015 / 2)  # the first step ramps from rest (trapezoid)
    assert odo.pose.x_m == pytest.approx(predicted)
    odo.update({19: 30, 20: 0}, 0.15)  # the next read covers only the time since the lost one
    assert odo.pose.x_m == pytest.approx(predicted + 0.030, abs=1e-3)
