"""Dead reckoning from the robot's own reports, with no I/O: pose and velocity in SI units.

Create 2 (and any frame holding packets 43/44): difference each wheel's cumulative encoder count against
the previous frame with the signed 16-bit wrap, delta = ((new - prev + 32768) & 0xFFFF) - 32768, which is
right across rollover in both directions (libcreate's ``(ticks % 65535) + 1`` is not; oi_facts.md §6).
The encoders are not quadrature: they count in the *commanded* direction, and up under a zero command
(oi_facts.md §3), so a wheel still rolling backward after a stop, or through a reversal, would read as
moving forward. So the count's magnitude is kept and its sign taken from a model of the wheel: its
speed ramps toward the commanded one at ``wheel_accel_mps2`` (an assumption: the simulator's default
motor limit), and the travel takes the sign of the model's speed over the interval; once the model has
stopped under a zero command, late counts keep the last direction of motion. Errors are confined to
the moments a reversing wheel passes zero speed, where it travels little. Without any command (none
sent since connect) the counts are taken as they come.

Create 1 (packets 19 distance / 20 angle, integers since the last read): the firmware truncates each
report toward zero and, as users report and the simulator does by default, drops the remainder, so at a
15 ms stream a slow turn reads 0 degrees every frame, and a 3 % motor mismatch (a ~2 deg/s drift at
0.3 m/s) is never seen. So the counters are read rarely (the driver queries them every ~0.5 s, see
create.py) and the pose is dead-reckoned in between (:meth:`Odometry.predict`) from the commanded wheel
speeds, each ramping toward its command at ``wheel_accel_mps2`` and multiplied by a learned per-wheel
gain. A read (:meth:`Odometry.update` with 19/20) closes the interval: the robot's counter is the
interval's motion plus, with ``truncation="keep"``, the remainder it kept from the last read (estimated
here, 0 with "drop"). The predicted counter is clamped into the interval the truncated report allows
(n > 0: [n, n + 1); n < 0: (n - 1, n]; n = 0: (-1, 1)), and the interval's predicted arc is
re-integrated from the interval's start pose with the distance and heading corrections spread over its
steps in proportion to their wheel travel, so the measured motion replaces the predicted one.

Bounds: the interval's estimate is within one unit of the truth (1 mm, 1 degree; two if a 0 report
meets a prediction of the wrong sign) whatever the prediction, so an unmodelled drift costs at most
1 degree per read instead of per frame. The per-wheel gains (the ratio of true to commanded wheel
travel) are a forgetting least-squares fit of the reads against the commanded travel (the read taken as
the middle of its truncation interval with "drop", as reported with "keep", both unbiased), so after a
few reads the prediction follows a mismatched motor and the clamp rarely acts. A wrong ``truncation``
costs up to a unit per read (keep-firmware read as "drop" over-counts, the reverse under-counts); a
wheel held (stalled) while commanded accrues up to a unit per read; a reset() while moving misplaces
the motion since the last read. Reports taken before any command are summed as they are.
"""

from __future__ import annotations

import math
import os
from collections import deque
from collections.abc import Mapping
from typing import Literal, NamedTuple

from firmware_protocol.models import Model, as_model, geometry
from firmware_protocol.sensors import encoder_delta

Truncation = Literal["drop", "keep"]

#: Velocity estimate window: long enough to smooth 0.44 mm encoder steps at 15 ms frames.
VELOCITY_WINDOW_S = 0.1
#: Create 1 wheel-gain fit: reads are forgotten with this time constant (s of read intervals), and a
#: gain is only used once the fit holds this much commanded travel (m, root of the weighted squares).
GAIN_MEMORY_S = float(os.environ.get('ODO_MEM', '30'))
GAIN_MIN_TRAVEL_M = 0.1
#: A learned gain never leaves this band: beyond it the wheel is blocked or broken, not mismatched.
GAIN_BAND = (0.8, 1.25)


class Pose2D(NamedTuple):
    """A planar pose in the odometry frame: metres, and heading in radians (CCW, wrapped to (-pi, pi])."""

    x_m: float
    y_m: float
    heading_rad: float


class Velocity(NamedTuple):
    """Forward speed and turn rate estimated from recent updates."""

    v_mps: float
    omega_radps: float


def _wrap_angle(angle_rad: float) -> float:
    wrapped = math.remainder(angle_rad, math.tau)
    return math.pi if wrapped == -math.pi else wrapped


def reconcile_truncated(reported: int, predicted: float) -> float:
    """The predicted increment clamped into what a truncated-toward-zero integer report allows."""
    if reported > 0:
        return min(max(predicted, float(reported)), reported + 1.0)
    if reported < 0:
        return min(max(predicted, reported - 1.0), float(reported))
    return min(max(predicted, -1.0), 1.0)


import os
MODE = os.environ.get("ODO_MODE", "clamp")
def OBSERVE(report, counter, pred):
    if MODE == "clamp":
        return counter
    if MODE == "hybrid":
        return counter if counter == pred else _interval_middle(report, counter)
    return _interval_middle(report, counter)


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
    return Pose2D(x, y, _wrap_angle(theta + dtheta_rad))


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
        wheel_accel_mps2: float = 1.5,
    ) -> None:
        self.model = as_model(model)
        geo = geometry(self.model)
        self.wheel_base_m = float(wheel_base_m if wheel_base_m is not None else geo.wheel_base_m)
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
        # Create 2's 72 mm wheel and 508.8 counts/rev; Create 1 reports no counts, so any 43/44 use C2's.
        self._m_per_count = (geo.mm_per_count or geometry(Model.CREATE2).mm_per_count or 0.0) / 1000.0
        self._pose = Pose2D(0.0, 0.0, 0.0)
        self._prev_counts: tuple[int, int] | None = None
        self._command: tuple[float, float] | None = None
        self._model_mps = [0.0, 0.0]  # each wheel's speed as the ramp model predicts it
        self._last_direction = [1.0, 1.0]  # each wheel's last direction of motion (model)
        self._recent: deque[tuple[float, float, float]] = deque()
        self._recent_dt = 0.0
        # Create 1 interval since the last 19/20 read: its start pose and its predicted steps, each
        # (dt_s, left_m, right_m, left_cmd_m, right_cmd_m) in counter space (before the calibration
        # scales): predicted travel with the learned gain, and commanded-model travel without it.
        self._interval_start = self._pose
        self._steps: list[tuple[float, float, float, float, float]] = []
        self._remainder = [0.0, 0.0]  # the robot's kept fractions of 19 (mm) and 20 (deg), estimated
        self._gain_fit = [[0.0, 0.0], [0.0, 0.0]]  # per wheel: sum(w c y), sum(w c^2), metres
        self._gain = [1.0, 1.0]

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
        self._model_mps = [0.0, 0.0]
        self._recent.clear()
        self._recent_dt = 0.0
        self._interval_start = self._pose
        self._steps.clear()

    def command(self, left_mps: float, right_mps: float) -> None:
        """Tell the odometry the wheel speeds the robot was commanded (the Create 1 prediction's input)."""
        self._command = (float(left_mps), float(right_mps))

    @property
    def commanded(self) -> bool:
        """True once a command was given (the Create 1 prediction has an input)."""
        return self._command is not None

    def skip_read(self, dt_s: float) -> Pose2D:
        """A Create 1 read was lost (the robot reset its counters): the interval keeps its prediction."""
        self.predict(dt_s)
        self._interval_start, self._steps = self._pose, []
        self._remainder = [0.0, 0.0]
        return self._pose

    @staticmethod
    def uses(values: Mapping[int, int]) -> bool:
        """True if a frame holds what an update needs: encoders 43+44, or distance 19 + angle 20."""
        return (43 in values and 44 in values) or (19 in values and 20 in values)

    # --- integration -------------------------------------------------------------------------------

    def update(self, frame_values: Mapping[int, int], dt_s: float) -> Pose2D:
        """Integrate one frame (``dt_s`` since the previous one) and return the new pose.

        Encoders are preferred when present; frames with neither encoders nor distance+angle change nothing.
        """
        if 43 in frame_values and 44 in frame_values:
            left_m, right_m = self._from_encoders(frame_values[43], frame_values[44], dt_s)
        elif 19 in frame_values and 20 in frame_values:
            return self._measure(frame_values[19], frame_values[20], dt_s)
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
        if self._command is None:
            return travel[0], travel[1]
        left_model, right_model = self._predict_travel(max(dt_s, 0.0))
        for wheel, model_m in enumerate((left_model, right_model)):
            if model_m != 0.0:
                self._last_direction[wheel] = math.copysign(1.0, model_m)
            travel[wheel] = math.copysign(abs(travel[wheel]), self._last_direction[wheel])
        return travel[0], travel[1]

    def predict(self, dt_s: float) -> Pose2D:
        """Dead-reckon ``dt_s`` from the commanded wheel speeds (Create 1 between reads of 19/20).

        Nothing moves before the first command. The step is kept until the next read corrects it.
        """
        if self._command is None or dt_s <= 0:
            return self._pose
        left_cmd, right_cmd = self._predict_travel(dt_s)
        left, right = left_cmd * self._gain[0], right_cmd * self._gain[1]
        self._steps.append((dt_s, left, right, left_cmd, right_cmd))
        distance, dtheta = self._body_motion(left, right)
        self._pose = advance(self._pose, distance, dtheta)
        self._remember(dt_s, distance, dtheta)
        return self._pose

    def _body_motion(self, left_m: float, right_m: float) -> tuple[float, float]:
        """Counter-space wheel travel to (distance, heading change), through the calibration scales."""
        left_m *= self.left_scale
        right_m *= self.right_scale
        return (left_m + right_m) / 2.0, (right_m - left_m) / self.wheel_base_m

    def _measure(self, distance_mm: int, angle_deg: int, dt_s: float) -> Pose2D:
        """Close the interval since the last read with its reports of 19 (mm) and 20 (degrees)."""
        self.predict(dt_s)
        if self._command is None:  # never commanded: nothing to reconcile with, sum as reported
            left, right = self._wheels(float(distance_mm), float(angle_deg))
            distance, dtheta = self._body_motion(left, right)
            self._pose = advance(self._pose, distance, dtheta)
            self._remember(dt_s, distance, dtheta)
            self._interval_start, self._steps = self._pose, []
            return self._pose
        steps = self._steps
        left_p = sum(s[1] for s in steps)
        right_p = sum(s[2] for s in steps)
        predicted = ((left_p + right_p) / 2.0 * 1000.0, math.degrees((right_p - left_p) / self.wheel_base_m))
        estimate: list[float] = []
        observed: list[float] = []
        for i, (report, p) in enumerate(zip((distance_mm, angle_deg), predicted, strict=True)):
            kept = self._remainder[i] if self.truncation == "keep" else 0.0
            counter = reconcile_truncated(report, kept + p)
            estimate.append(counter - kept)
            if self.truncation == "keep":
                self._remainder[i] = counter - report
                observed.append(float(report))  # kept remainders telescope: the sum of reports is exact
            else:
                observed.append(OBSERVE(report, counter, kept + p))
        self._fit_gains(self._wheels(*observed), steps)
        # Re-integrate the interval with the corrections spread in proportion to each step's wheel travel.
        weights = [abs(s[1]) + abs(s[2]) for s in steps]
        total = sum(weights)
        if total <= 0.0:
            weights, total = [s[0] for s in steps], sum(s[0] for s in steps)
        if total <= 0.0 or not steps:
            steps = [(0.0, 0.0, 0.0, 0.0, 0.0)]
            weights, total = [1.0], 1.0
        d_fix, a_fix = estimate[0] - predicted[0], estimate[1] - predicted[1]
        pose = self._interval_start
        for step, weight in zip(steps, weights, strict=True):
            share = weight / total
            d_mm = (step[1] + step[2]) / 2.0 * 1000.0 + d_fix * share
            a_deg = math.degrees((step[2] - step[1]) / self.wheel_base_m) + a_fix * share
            pose = advance(pose, *self._body_motion(*self._wheels(d_mm, a_deg)))
        self._pose = pose
        self._interval_start, self._steps = pose, []
        return pose

    def _wheels(self, distance_mm: float, angle_deg: float) -> tuple[float, float]:
        """(distance mm, angle deg) to each wheel's travel in metres (counter space)."""
        d = distance_mm / 1000.0
        half_diff = self.wheel_base_m * math.radians(angle_deg) / 2.0
        return d - half_diff, d + half_diff

    def _fit_gains(self, observed: tuple[float, float], steps: list[tuple[float, ...]]) -> None:
        """Fold one read into each wheel's forgetting least-squares gain (observed ~ gain * commanded)."""
        duration = sum(s[0] for s in steps)
        forget = math.exp(-duration / GAIN_MEMORY_S)
        for wheel in (0, 1):
            commanded = sum(s[3 + wheel] for s in steps)
            fit = self._gain_fit[wheel]
            fit[0] = forget * fit[0] + commanded * observed[wheel]
            fit[1] = forget * fit[1] + commanded * commanded
            if fit[1] >= GAIN_MIN_TRAVEL_M**2:
                self._gain[wheel] = min(GAIN_BAND[1], max(GAIN_BAND[0], fit[0] / fit[1]))

    def _predict_travel(self, dt_s: float) -> tuple[float, float]:
        """Each wheel's travel over ``dt_s`` as its speed ramps toward the command (trapezoid rule)."""
        assert self._command is not None
        step = self.wheel_accel_mps2 * dt_s
        travel = []
        for wheel in (0, 1):
            before = self._model_mps[wheel]
            after = before + max(-step, min(step, self._command[wheel] - before))
            self._model_mps[wheel] = after
            travel.append((before + after) / 2.0 * dt_s)
        return travel[0], travel[1]

    def _remember(self, dt_s: float, distance_m: float, dtheta_rad: float) -> None:
        if dt_s <= 0:
            return
        self._recent.append((dt_s, distance_m, dtheta_rad))
        self._recent_dt += dt_s
        while len(self._recent) > 1 and self._recent_dt - self._recent[0][0] >= VELOCITY_WINDOW_S:
            self._recent_dt -= self._recent.popleft()[0]
