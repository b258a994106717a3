"""Dead reckoning from the robot's own reports, with no I/O: pose and velocity in SI units.

Create 2 (and any frame holding packets 43/44): difference each wheel's cumulative encoder count against
the previous frame with the signed 16-bit wrap, delta = ((new - prev + 32768) & 0xFFFF) - 32768, which is
right across rollover in both directions (libcreate's ``(ticks % 65535) + 1`` is not; docs/oi_notes.md §6).
The encoders are not quadrature: they count in the *commanded* direction, and up under a zero command
(docs/oi_notes.md §3), so a wheel still rolling backward after a stop, or through a reversal, would read as
moving forward. So the count's magnitude is kept and its sign taken from a model of the wheel: its
speed ramps toward the commanded one at ``wheel_accel_mps2`` (default: the model's RobotSpec value,
whose source robot_spec.py gives; a calibrated robot profile overrides it), and the travel takes the
sign of the model's speed over the interval; once the model has stopped under a zero command, late
counts keep the last direction of motion. Errors are confined to the moments a reversing wheel passes
zero speed, where it travels little. Without any command (none sent since connect) the counts are taken
as they come.

Create 1 (packets 19 distance / 20 angle, integers since the last read): the firmware truncates each
report toward zero and, as users report and the simulator does by default, drops the remainder, so at a
15 ms stream a slow turn reads 0 degrees every frame, and a 3 % motor mismatch (a ~2 deg/s drift at
0.3 m/s) is never seen. So the counters are read rarely (the driver queries 19 every ~0.5 s and 20 every
~3 s, see create.py) and the pose is dead-reckoned in between (:meth:`Odometry.predict`) from the
commanded wheel speeds, each ramping toward its command at ``wheel_accel_mps2`` and multiplied by a
learned per-wheel gain. A read (:meth:`Odometry.update` with 19 and/or 20) closes that channel's
interval: the robot's counter is the interval's motion plus, with ``truncation="keep"``, the remainder it
kept from the last read (estimated here; 0 with "drop"). The predicted counter is clamped into what the
truncated report allows (n > 0: [n, n + 1); n < 0: (n - 1, n]; n = 0: (-1, 1)), the correction is spread
over the interval's steps in proportion to their wheel travel, and the held steps are re-integrated, so
the measured motion replaces the predicted one.

Wheel gains (true / commanded wheel travel). With "drop" (the default): the set of gains every read of
the last minute allows, each read a slab (the truncated report's interval, widened by
``SLAB_TOLERANCE_*``), intersected in gain_set.py; the gains are (1, 1) while the set holds them, else
its centroid. Least squares on the interval middles (the earlier fit) converged too slowly: 0.05 % off
after 20 m, 2-3 degrees of hidden heading on city_blocks under a 3 % mismatch (issue 13). The driver
reads the angle when the set could have turned the robot by about a degree since the last read
(:meth:`Odometry.angle_uncertainty_units`, create1_counters.py): once the gains are learned and the
tracking loop offsets the mismatch, what is left turns less than the (-1, 1) degree a 0 report allows
per 3 s, and only a longer interval can see it. With "keep": a forgetting weighted least-squares fit
(60 s memory, a weak prior at 1) of the reads against the commanded travel; a read the prediction
agrees with (to 0.3 unit) teaches only the clamp's correction; a gain is used only once it differs from
1 by 3 standard deviations, so perfect wheels stay exact. When the gains change, the last ~20 angle
intervals are re-estimated with them (each still within its report) and the difference is applied as a
turn at the current pose: the turn hidden before the mismatch was known is recovered, without moving the
pose at once. A read whose interval holds a contact (a bump, wheel drop or cliff in the stream, via
odometry_feed.py), a stop the firmware made itself, or a step command that leaves the model on the
motors' accel limit (``STEP_COMMAND_MPS``) still corrects the pose but is no gain sample
(:meth:`Odometry.slipped`; issue 18).

Bounds and limits: an interval's estimate is within one unit of the truth (1 mm, 1 degree; two if a 0
report meets a prediction of the wrong sign) whatever the prediction, so an unlearned drift costs at
most 1 degree per angle read instead of per frame; once learned, the residual is the gain's error. A
turn that stays inside (-1, 1) degree per read (a small mismatch, or one the tracking loop offsets) can
never be observed with "drop". A wrong ``truncation`` costs up to a unit per read; a wheel held (stalled)
while commanded accrues up to a unit per read; command latency is not modelled (the reads absorb it); a
reset() while moving misplaces the motion since the last read. Reports before any command are summed as
they are. A stream carrying 19/20 itself is handled the same way, one frame per interval.

Link latency: the odometry's clock is the arrival time of the robot's reports, so a command sent now
shows in them only after the outbound latency (host to robot) plus the inbound one (robot to host: a USB
adapter's 16 ms receive batching). ``command_delay_s`` (the driver sets it to the round trip it measured
at connect, which holds both) delays each command's effect on the wheel model by that much; without it,
over a 60 ms link the prediction runs ahead of the robot by 60 ms of every speed change, and each read
pulls it back. A stop observed in the robot's own reports (Passive mode) acts at once (``immediate``).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from typing import Literal, NamedTuple

from create_vc.driver.gain_set import GainSet, Slab
from create_vc.geometry import wrap_angle
from firmware_protocol.models import Model, as_model
from firmware_protocol.robot_spec import robot_spec
from firmware_protocol.sensors import encoder_delta

Truncation = Literal["drop", "keep"]

#: Velocity estimate window: long enough to smooth 0.44 mm encoder steps at 15 ms frames.
VELOCITY_WINDOW_S = 0.1
#: Create 1 wheel-gain fit: reads are forgotten with this time constant (s of read intervals), and a
#: gain is only used once the fit holds this much commanded travel (m, root of the weighted squares).
GAIN_MEMORY_S = 60.0
#: The prior's weight: a gain of 1 known to about 2 % (1 / 0.02^2), so that a direction the reads have
#: not yet measured (all straight driving, say) stays at 1.
GAIN_PRIOR_WEIGHT = 2500.0
#: A prediction this far (units) outside a report's interval is wrong, not just late or early by a few ms.
#: Angle intervals kept for re-estimation when the gains change (about a minute at 3 s reads).
ANGLE_HISTORY = 20
#: A learned gain is used once it differs from 1 by this many of its standard deviations.
GAIN_SIGNIFICANCE = 3.0
CONTRADICTION_UNITS = 0.3
#: Standard deviation of a truncated report's reading (a uniform unit: 1/sqrt(12)), in m and rad.
_SIGMA_M = 0.001 / math.sqrt(12.0)
_SIGMA_RAD = math.radians(1.0) / math.sqrt(12.0)
#: A learned gain never leaves this band: beyond it the wheel is blocked or broken, not mismatched.
GAIN_BAND = (0.8, 1.25)
#: "drop" slabs (gain_set.py) are widened by this much of a unit, plus this fraction of the interval's
#: predicted motion: what the wheel model cannot know (a read's instant within a few ms of a speed
#: change, the ramp's shape), measured on the simulator as up to ~0.1 unit on a straight read.
SLAB_TOLERANCE_UNITS = 0.15
SLAB_TOLERANCE_FRACTION = 0.005
#: A wheel model this far (m/s) from its command is accelerating or braking at the motors' limit (a step
#: command: a stop from speed, a start from rest): the read over it is no sample of the gains (see
#: :meth:`Odometry.slipped`). The executive's own ramps keep the model within ~2 mm/s of the command.
STEP_COMMAND_MPS = 0.05
#: This many "drop" slabs contradicting the older ones (gain_set.py) mean the model is wrong: fall back.
SLABS_SKIPPED_FALLBACK = 3


class Pose2D(NamedTuple):
    """A planar pose in the odometry frame: metres, and heading in radians (CCW, wrapped to (-pi, pi])."""

    x_m: float
    y_m: float
    heading_rad: float


class Velocity(NamedTuple):
    """Forward speed and turn rate estimated from recent updates."""

    v_mps: float
    omega_radps: float


def reconcile_truncated(reported: int, predicted: float) -> float:
    """The predicted increment clamped into what a truncated-toward-zero integer report allows."""
    if reported > 0:
        return min(max(predicted, float(reported)), reported + 1.0)
    if reported < 0:
        return min(max(predicted, reported - 1.0), float(reported))
    return min(max(predicted, -1.0), 1.0)


def _interval_middle(report: int, counter: float) -> float:
    """The middle of the truth interval a truncated report allows (an unbiased reading with "drop").

    For a 0 report the side is taken from the reconciled estimate and the middle only if that estimate
    reaches half a unit; a near-zero motion stays as estimated (it tells nothing about a gain).
    """
    if report > 0:
        return report + 0.5
    if report < 0:
        return report - 0.5
    return math.copysign(0.5, counter) if abs(counter) >= 0.5 else counter


def advance(pose: Pose2D, distance_m: float, dtheta_rad: float) -> Pose2D:
    """Move ``pose`` along the arc of length ``distance_m`` that turns by ``dtheta_rad`` (exact for arcs)."""
    x, y, theta = pose
    if abs(dtheta_rad) < 1e-9:
        x += distance_m * math.cos(theta + dtheta_rad / 2.0)
        y += distance_m * math.sin(theta + dtheta_rad / 2.0)
    else:
        r = distance_m / dtheta_rad
        x += r * (math.sin(theta + dtheta_rad) - math.sin(theta))
        y -= r * (math.cos(theta + dtheta_rad) - math.cos(theta))
    return Pose2D(x, y, wrap_angle(theta + dtheta_rad))


class Odometry:
    """Integrates wheel reports into a pose; per-wheel scale factors and the wheel base are for calibration.

    ``left_scale``/``right_scale`` multiply each wheel's measured travel (1.0 = nominal); ``wheel_base_m``
    defaults to the model's axle (Create 1 0.258 m, Create 2 0.235 m).
    """

    def __init__(
        self,
        model: Model | str,
        wheel_base_m: float | None = None,
        left_scale: float = 1.0,
        right_scale: float = 1.0,
        *,
        truncation: Truncation = "drop",
        wheel_accel_mps2: float | None = None,
        command_delay_s: float = 0.0,
    ) -> None:
        self.model = as_model(model)
        geo = robot_spec(self.model)
        if wheel_accel_mps2 is None:
            wheel_accel_mps2 = geo.wheel_accel_mps2
        self.wheel_base_m = float(wheel_base_m if wheel_base_m is not None else geo.wheel_base_m)
        #: The axle the firmware computes packet 20 (Create 1 angle) and Drive arcs with: always the
        #: model's nominal one. ``wheel_base_m`` is the robot's true (calibrated) axle, which turns the body.
        self.counter_base_m = geo.wheel_base_m
        if not self.wheel_base_m > 0:
            raise ValueError(f"wheel_base_m must be positive, got {wheel_base_m!r}")
        if not (left_scale > 0 and right_scale > 0):
            raise ValueError(f"wheel scales must be positive, got left {left_scale!r}, right {right_scale!r}")
        if truncation not in ("drop", "keep"):
            raise ValueError(f"truncation must be 'drop' or 'keep', got {truncation!r}")
        self.left_scale = float(left_scale)
        self.right_scale = float(right_scale)
        self.truncation: Truncation = truncation
        self.wheel_accel_mps2 = float(wheel_accel_mps2)
        if not (math.isfinite(command_delay_s) and command_delay_s >= 0.0):
            raise ValueError(f"command_delay_s must be 0 or more seconds, got {command_delay_s!r}")
        #: How long after command() the robot's reports show the command (s; see the module notes).
        self.command_delay_s = float(command_delay_s)
        # Create 2's 72 mm wheel and 508.8 counts/rev; Create 1 reports no counts, so any 43/44 use C2's.
        self._m_per_count = (geo.mm_per_count or robot_spec(Model.CREATE2).mm_per_count or 0.0) / 1000.0
        self._pose = Pose2D(0.0, 0.0, 0.0)
        self._prev_counts: tuple[int, int] | None = None
        self._command: tuple[float, float] | None = None  # the command in effect on the wheel model
        # Commands given but not yet in effect: (wheel-model time they take effect, (left, right)).
        self._queued: deque[tuple[float, tuple[float, float]]] = deque()
        self._model_time_s = 0.0  # the wheel model's clock: the sum of the intervals predicted
        self._model_mps = [0.0, 0.0]  # each wheel's speed as the ramp model predicts it
        self._last_direction = [1.0, 1.0]  # each wheel's last direction of motion (model)
        self._recent: deque[tuple[float, float, float]] = deque()
        self._recent_dt = 0.0
        # Create 1: the steps since the older of the last distance and angle reads, from ``_base_pose``;
        # each [dt_s, distance_mm, angle_deg, left_cmd_m, right_cmd_m, revision] in counter space (before
        # the calibration scales): the best estimate so far, the commanded-model travel (no gain), and
        # 1.0 for a heading revision (_revise_headings), which no read reconciles.
        # ``_open[c]`` is the index of the first step channel c (0 distance, 1 angle) has not measured.
        self._base_pose = self._pose
        self._steps: list[list[float]] = []
        self._open = [0, 0]
        self._remainder = [0.0, 0.0]  # the robot's kept fractions of 19 (mm) and 20 (deg), estimated
        # Gain fit: normal equations of weighted least squares in (left gain, right gain), with a prior.
        self._normal = [[GAIN_PRIOR_WEIGHT, 0.0], [0.0, GAIN_PRIOR_WEIGHT]]
        self._rhs = [GAIN_PRIOR_WEIGHT, GAIN_PRIOR_WEIGHT]
        self._gain = [1.0, 1.0]
        self._ls_gain = [1.0, 1.0]  # the least-squares fit's ("keep", and "drop" when the slabs disagree)
        self._gain_set = GainSet(GAIN_BAND, GAIN_MEMORY_S)  # "drop": the gains the reads allow
        # Recent closed angle intervals ("drop" only): [report, left_cmd_m, right_cmd_m, estimate_deg],
        # re-estimated when the gains change (see _revise_headings).
        self._angle_history: deque[list[float]] = deque(maxlen=ANGLE_HISTORY)
        # Per channel (0 distance, 1 angle): the open interval holds a contact or a firmware stop
        # (:meth:`slipped`), so its read corrects the pose but teaches the gains nothing.
        self._slipped = [False, False]

    # --- state -------------------------------------------------------------------------------------

    @property
    def pose(self) -> Pose2D:
        return self._pose

    @property
    def velocity(self) -> Velocity:
        """Mean forward speed and turn rate over the last ~0.1 s of updates (0 before any)."""
        if self._recent_dt <= 0:
            return Velocity(0.0, 0.0)
        d = sum(item[1] for item in self._recent)
        a = sum(item[2] for item in self._recent)
        return Velocity(d / self._recent_dt, a / self._recent_dt)

    @property
    def wheel_gains(self) -> tuple[float, float]:
        """The learned Create 1 wheel gains (true / commanded wheel travel; 1.0 until enough reads)."""
        return self._gain[0], self._gain[1]

    def reset(self, pose: Pose2D | None = None) -> None:
        """Set the pose (default the origin) and forget the velocity; the next encoder frame re-baselines.

        The learned Create 1 gains are kept (they belong to the robot); reset at rest (see module notes).
        """
        self._pose = Pose2D(*pose) if pose is not None else Pose2D(0.0, 0.0, 0.0)
        self._prev_counts = None
        if self._queued:
            self._command = self._queued[-1][1]
            self._queued.clear()
        self._model_mps = [0.0, 0.0]
        self._recent.clear()
        self._recent_dt = 0.0
        self._base_pose = self._pose
        self._steps.clear()
        self._open = [0, 0]
        # Past angle intervals belong to the old pose: revising them after the reset would turn the new
        # pose by the old path's hidden turn (seen as a 50° swerve when calibration runs follow each other).
        self._angle_history.clear()

    def command(self, left_mps: float, right_mps: float, *, immediate: bool = False) -> None:
        """Tell the odometry the wheel speeds the robot was commanded (the Create 1 prediction's input).

        The command acts on the wheel model ``command_delay_s`` later, or at once if ``immediate``.
        """
        command = (float(left_mps), float(right_mps))
        if immediate or self.command_delay_s <= 0.0:
            self._queued.clear()
            self._command = command
        else:
            self._queued.append((self._model_time_s + self.command_delay_s, command))

    def slipped(self, channels: tuple[int, ...] = (0, 1)) -> None:
        """The robot met something the wheel model does not know: a bump, a wheel drop or a cliff seen in
        the stream, or a stop the firmware made itself (Passive: its own deceleration, not the ramp's).

        The reads that close the open intervals still correct the pose, but are no sample of the wheel
        gains. The model predicts the motors' accel-limited response to the commands; against a hard stop
        or a contact the wheels slip, skid or are held, so a read over such an interval differs from the
        prediction for reasons that are not the gains. Issue 18: a distance read spanning a bump's hard
        stop (130 mm against 131.87 predicted) taught gains (0.9974, 0.9971) to perfect wheels, 1.6 degrees
        of hidden heading over the next 15 m and a +60 mm braking violation (city_blocks, Create 1).
        ``channels``: 0 distance, 1 angle (default both).
        """
        for channel in channels:
            self._slipped[channel] = True

    @property
    def wheels_moving(self) -> bool:
        """Whether the wheel model has a wheel turning or commanded to turn (now or queued)."""
        commands = [c for _, c in self._queued] + ([self._command] if self._command is not None else [])
        return any(self._model_mps) or any(any(c) for c in commands)

    @property
    def commanded(self) -> bool:
        """True once a command was given (the Create 1 prediction has an input)."""
        return self._command is not None or bool(self._queued)

    def skip_read(self, dt_s: float, channels: tuple[int, ...] = (19, 20)) -> Pose2D:
        """A Create 1 read of ``channels`` was lost (the robot reset those counters): keep the prediction."""
        self.predict(dt_s)
        for packet in channels:
            channel = packet - 19
            self._open[channel] = len(self._steps)
            self._remainder[channel] = 0.0
            self._slipped[channel] = False
        self._trim()
        return self._pose

    def angle_uncertainty_units(self) -> float | None:
        """How far (degrees) the robot's angle counter since its last read may be from the prediction, for
        any gains the "drop" reads still allow (gain_set.py); None with "keep" (no gain set).

        The driver reads packet 20 when this reaches about a unit (create1_counters.py): sooner, a read
        cannot tell the gains apart (its report allows a unit either way, or two for a 0), later, the
        prediction's error may pass a unit before a read corrects it.
        """
        if self.truncation != "drop" or self._slabs_disagree():
            return None
        steps = self._steps[self._open[1] :]
        left = sum(step[3] for step in steps)
        right = sum(step[4] for step in steps)
        row = (-left / self.counter_base_m, right / self.counter_base_m)
        g = self._gain
        spread = max(abs(row[0] * (v[0] - g[0]) + row[1] * (v[1] - g[1])) for v in self._gain_set.polygon)
        return math.degrees(spread)

    @staticmethod
    def uses(values: Mapping[int, int]) -> bool:
        """True if a frame holds what an update needs: encoders 43+44, or distance 19 and/or angle 20."""
        return (43 in values and 44 in values) or 19 in values or 20 in values

    # --- integration -------------------------------------------------------------------------------

    def update(self, frame_values: Mapping[int, int], dt_s: float) -> Pose2D:
        """Integrate one frame (``dt_s`` since the previous one) and return the new pose.

        Encoders are preferred when present; frames with neither encoders nor distance+angle change nothing.
        """
        if 43 in frame_values and 44 in frame_values:
            left_m, right_m = self._from_encoders(frame_values[43], frame_values[44], dt_s)
        elif (19 in frame_values or 20 in frame_values) and self._prev_counts is None:
            return self._measure(frame_values.get(19), frame_values.get(20), dt_s)
        else:
            return self._pose
        left_m *= self.left_scale
        right_m *= self.right_scale
        distance = (left_m + right_m) / 2.0
        dtheta = (right_m - left_m) / self.wheel_base_m
        self._pose = advance(self._pose, distance, dtheta)
        self._remember(dt_s, distance, dtheta)
        return self._pose

    def _from_encoders(self, left_counts: int, right_counts: int, dt_s: float) -> tuple[float, float]:
        previous, self._prev_counts = self._prev_counts, (left_counts, right_counts)
        if previous is None:
            return 0.0, 0.0  # the first reading is only a baseline
        travel = [
            encoder_delta(left_counts, previous[0]) * self._m_per_count,
            encoder_delta(right_counts, previous[1]) * self._m_per_count,
        ]
        if not self.commanded:
            return travel[0], travel[1]
        left_model, right_model = self._predict_travel(max(dt_s, 0.0))
        for wheel, model_m in enumerate((left_model, right_model)):
            if model_m != 0.0:
                self._last_direction[wheel] = math.copysign(1.0, model_m)
            travel[wheel] = math.copysign(abs(travel[wheel]), self._last_direction[wheel])
        return travel[0], travel[1]

    def predict(self, dt_s: float) -> Pose2D:
        """Dead-reckon ``dt_s`` from the commanded wheel speeds (Create 1 between reads of 19/20).

        Nothing moves before the first command. The step is kept until the reads have corrected it.
        """
        if not self.commanded or dt_s <= 0:
            return self._pose
        left_cmd, right_cmd = self._predict_travel(dt_s)
        left, right = left_cmd * self._gain[0], right_cmd * self._gain[1]
        step = [dt_s, (left + right) / 2.0 * 1000.0, math.degrees((right - left) / self.counter_base_m)]
        self._steps.append([*step, left_cmd, right_cmd, 0.0])
        distance, dtheta = self._body_motion(step[1], step[2])
        self._pose = advance(self._pose, distance, dtheta)
        self._remember(dt_s, distance, dtheta)
        return self._pose

    def _body_motion(self, distance_mm: float, angle_deg: float) -> tuple[float, float]:
        """Counter-space (distance mm, angle deg) to the body's (distance m, heading change rad), through
        each wheel's calibration scale: the firmware's nominal axle unpacks the wheels, the calibrated
        one turns the body."""
        d = distance_mm / 1000.0
        half_diff = self.counter_base_m * math.radians(angle_deg) / 2.0
        left_m, right_m = (d - half_diff) * self.left_scale, (d + half_diff) * self.right_scale
        return (left_m + right_m) / 2.0, (right_m - left_m) / self.wheel_base_m

    def _measure(self, distance_mm: int | None, angle_deg: int | None, dt_s: float) -> Pose2D:
        """Close the distance and/or angle interval since their last reads with the reports (mm, degrees)."""
        self.predict(dt_s)
        if not self.commanded:  # never commanded: nothing to reconcile with, sum as reported
            distance, dtheta = self._body_motion(float(distance_mm or 0), float(angle_deg or 0))
            self._pose = advance(self._pose, distance, dtheta)
            self._remember(dt_s, distance, dtheta)
            self._base_pose, self._steps, self._open = self._pose, [], [0, 0]
            return self._pose
        for channel, report in enumerate((distance_mm, angle_deg)):
            if report is not None:
                self._close(channel, report)
        # Re-integrate every step still held from the base pose with the corrected motions.
        pose = self._base_pose
        for step in self._steps:
            pose = advance(pose, *self._body_motion(step[1], step[2]))
        self._pose = pose
        self._trim()
        return pose

    def _close(self, channel: int, report: int) -> None:
        """Reconcile one channel's interval with its report, spread the correction, fold it into the fit."""
        steps = self._steps[self._open[channel] :]
        self._open[channel] = len(self._steps)
        learn, self._slipped[channel] = not self._slipped[channel], False
        if not steps:
            return
        predicted = sum(step[1 + channel] for step in steps if not step[5])
        kept = self._remainder[channel] if self.truncation == "keep" else 0.0
        counter = reconcile_truncated(report, kept + predicted)
        estimate = counter - kept
        if self.truncation == "keep":
            self._remainder[channel] = counter - report
            observed = float(report)  # kept remainders telescope: the sum of reports is exact
        elif abs(counter - kept - predicted) <= CONTRADICTION_UNITS:
            # The prediction agrees with the report, or nearly (timing: the robot reads its counters a
            # reply's transmit time before the host sees them): learn only the clamp's correction.
            observed = estimate
        else:  # the report contradicts the prediction: the middle of its interval is an unbiased reading
            observed = _interval_middle(report, counter)
        weights = [abs(step[3]) + abs(step[4]) for step in steps]
        total = sum(weights)
        if total <= 0.0:
            weights, total = [step[0] for step in steps], sum(step[0] for step in steps)
        fix = estimate - predicted
        for step, weight in zip(steps, weights, strict=True):
            step[1 + channel] += fix * weight / total if total > 0.0 else 0.0
        left = sum(step[3] for step in steps)
        right = sum(step[4] for step in steps)
        if channel == 0:  # distance (m) = (gL l + gR r) / 2
            row, y, sigma = (left / 2.0, right / 2.0), observed / 1000.0, _SIGMA_M
        else:  # angle (rad) = (gR r - gL l) / wheel base
            row, y = (-left / self.counter_base_m, right / self.counter_base_m), math.radians(observed)
            sigma = _SIGMA_RAD
        if not learn:  # a contact or a firmware stop in the interval: no gain sample (see slipped())
            return
        if channel == 1 and self.truncation == "drop":
            self._angle_history.append([float(report), left, right, estimate])
        before = tuple(self._gain)
        self._fit(row, y, 1.0 / sigma**2, sum(step[0] for step in steps))
        if self.truncation == "drop":
            self._fit_slab(channel, report, predicted, row)
        if tuple(self._gain) != before:
            self._revise_headings()

    def _revise_headings(self) -> None:
        """Re-estimate the recent angle intervals with the new gains, each kept within its own report.

        A turn hidden before the gains were known (a mismatched motor during the first seconds) is
        otherwise never recovered: later reads only measure later increments. The change of heading is
        applied as a turn at the current pose: rotating the past would move the pose by centimetres at once.
        """
        delta = 0.0
        for entry in self._angle_history:
            report, left, right, used = entry
            predicted = math.degrees((self._gain[1] * right - self._gain[0] * left) / self.counter_base_m)
            revised = reconcile_truncated(int(report), predicted)
            delta += revised - used
            entry[3] = revised
        if delta:  # a turn in place now (a marked step no read reconciles), so no position jumps
            self._steps.append([0.0, 0.0, delta, 0.0, 0.0, 1.0])

    def _fit_slab(self, channel: int, report: int, predicted: float, row: tuple[float, float]) -> None:
        """A "drop" read as a slab of gains (gain_set.py): the truncated report's interval, widened."""
        if report > 0:
            lo, hi = float(report), report + 1.0
        elif report < 0:
            lo, hi = report - 1.0, float(report)
        else:
            lo, hi = -1.0, 1.0
        tol = SLAB_TOLERANCE_UNITS + SLAB_TOLERANCE_FRACTION * abs(predicted)
        unit = 0.001 if channel == 0 else math.radians(1.0)
        slab = Slab(row, (lo - tol) * unit, (hi + tol) * unit, self._model_time_s)
        direction = (
            -sum(e[1] for e in self._angle_history) / self.counter_base_m,
            sum(e[2] for e in self._angle_history) / self.counter_base_m,
        )
        gains = self._gain_set.add(slab, direction if self._angle_history else None)
        if not self._slabs_disagree():
            self._gain = [gains[0], gains[1]]

    def _slabs_disagree(self) -> bool:
        """Whether several recent "drop" reads contradict the others (firmware that keeps the remainder
        though "drop" was assumed, a wheel slipping on the floor): then the least-squares gains are used
        and the angle is read on its fixed schedule, as before issue 13."""
        return self._gain_set.skipped >= SLABS_SKIPPED_FALLBACK

    def _fit(self, row: tuple[float, float], y: float, weight: float, duration_s: float) -> None:
        """One observation y ~ row . (gL, gR) into the forgetting least squares; solve for the gains."""
        forget = math.exp(-duration_s / GAIN_MEMORY_S)
        a, b = self._normal, self._rhs
        for i in (0, 1):
            b[i] = forget * b[i] + (1.0 - forget) * GAIN_PRIOR_WEIGHT + weight * row[i] * y
            for j in (0, 1):
                prior = GAIN_PRIOR_WEIGHT if i == j else 0.0
                a[i][j] = forget * a[i][j] + (1.0 - forget) * prior + weight * row[i] * row[j]
        det = a[0][0] * a[1][1] - a[0][1] * a[1][0]
        if det <= 0.0:
            return
        gains = ((a[1][1] * b[0] - a[0][1] * b[1]) / det, (a[0][0] * b[1] - a[1][0] * b[0]) / det)
        sigmas = (math.sqrt(a[1][1] / det), math.sqrt(a[0][0] / det))  # from the inverse normal matrix
        # A gain is used only once it differs from nominal significantly: perfect wheels stay exact.
        self._ls_gain = [
            min(GAIN_BAND[1], max(GAIN_BAND[0], g)) if abs(g - 1.0) > GAIN_SIGNIFICANCE * sigma else 1.0
            for g, sigma in zip(gains, sigmas, strict=True)
        ]
        if self.truncation == "keep" or self._slabs_disagree():
            self._gain = list(self._ls_gain)

    def _trim(self) -> None:
        """Fold the steps both channels have measured into the base pose."""
        done = min(self._open)
        if done:
            pose = self._base_pose
            for step in self._steps[:done]:
                pose = advance(pose, *self._body_motion(step[1], step[2]))
            self._base_pose = pose
            del self._steps[:done]
            self._open = [i - done for i in self._open]

    def _predict_travel(self, dt_s: float) -> tuple[float, float]:
        """Each wheel's travel over ``dt_s`` as its speed ramps toward the command in effect (trapezoid
        rule), taking up each queued command at its time."""
        end = self._model_time_s + dt_s
        travel = [0.0, 0.0]
        while True:
            due = self._queued[0][0] if self._queued else math.inf
            piece_end = min(due, end)
            piece = piece_end - self._model_time_s
            if piece > 0.0 and self._command is not None:
                step = self.wheel_accel_mps2 * piece
                # A step command on the ramp: its onset, known to a few ms, rules the read. The distance
                # sees the wheels' mean lag, the angle half their difference's (a straight stop shifts
                # both wheels alike and turns nothing).
                (cl, cr), (ml, mr) = self._command, self._model_mps
                lags = (abs(cl + cr - ml - mr) / 2.0, abs(cr - cl - mr + ml) / 2.0)
                self.slipped(tuple(c for c in (0, 1) if lags[c] > STEP_COMMAND_MPS))
                for wheel in (0, 1):
                    before = self._model_mps[wheel]
                    after = before + max(-step, min(step, self._command[wheel] - before))
                    self._model_mps[wheel] = after
                    travel[wheel] += (before + after) / 2.0 * piece
            self._model_time_s = max(self._model_time_s, piece_end)
            if due > end:
                break
            self._command = self._queued.popleft()[1]
        return travel[0], travel[1]

    def _remember(self, dt_s: float, distance_m: float, dtheta_rad: float) -> None:
        if dt_s <= 0:
            return
        self._recent.append((dt_s, distance_m, dtheta_rad))
        self._recent_dt += dt_s
        while len(self._recent) > 1 and self._recent_dt - self._recent[0][0] >= VELOCITY_WINDOW_S:
            self._recent_dt -= self._recent.popleft()[0]
