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
15 ms stream a slow turn reads 0 degrees every frame. Method (``truncation="drop"``): predict the
increment from the commanded wheel speeds (see :meth:`Odometry.command`), each ramping toward its
command at ``wheel_accel_mps2``, integrated over the frame interval; then clamp the prediction into the
interval the truncated report allows: for a report n > 0 the truth lies in [n, n + 1), for n < 0 in
(n - 1, n], for n = 0 in (-1, 1). The predicted wheel speeds are then set to what the reconciled
increments imply, so a wrong ramp cannot persist.

Limits: the per-read error is never larger than the prediction's, and below one unit (1 mm, 1 degree;
two if a 0 report meets a prediction of the wrong sign), so it is small when the wheels follow the
command. If the wheels are held (stalled, lifted) while commanded, up to 1 mm and 1 degree per read can
accrue (the reports cannot tell a stall from slow motion); frames lost to corruption lose their
increments; a real robot's ramp differs from the assumed one (the clamp bounds that error too). With
``truncation="keep"`` (firmware that carries the remainder) the reports are summed as they are.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from typing import Literal, NamedTuple

from firmware_protocol.models import Model, as_model, geometry
from firmware_protocol.sensors import encoder_delta

Truncation = Literal["drop", "keep"]

#: Velocity estimate window: long enough to smooth 0.44 mm encoder steps at 15 ms frames.
VELOCITY_WINDOW_S = 0.1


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

    def reset(self, pose: Pose2D | None = None) -> None:
        """Set the pose (default the origin) and forget the velocity; the next encoder frame re-baselines."""
        self._pose = Pose2D(*pose) if pose is not None else Pose2D(0.0, 0.0, 0.0)
        self._prev_counts = None
        self._model_mps = [0.0, 0.0]
        self._recent.clear()
        self._recent_dt = 0.0

    def command(self, left_mps: float, right_mps: float) -> None:
        """Tell the odometry the wheel speeds the robot was commanded (the Create 1 prediction's input)."""
        self._command = (float(left_mps), float(right_mps))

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
            left_m, right_m = self._from_distance_angle(frame_values[19], frame_values[20], dt_s)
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

    def _from_distance_angle(self, distance_mm: int, angle_deg: int, dt_s: float) -> tuple[float, float]:
        d_mm: float = float(distance_mm)
        a_deg: float = float(angle_deg)
        if self.truncation == "drop" and self._command is not None and dt_s > 0:
            left, right = self._predict_travel(dt_s)
            d_mm = reconcile_truncated(distance_mm, (left + right) / 2.0 * 1000.0)
            a_deg = reconcile_truncated(angle_deg, math.degrees((right - left) / self.wheel_base_m))
        d = d_mm / 1000.0
        half_diff = self.wheel_base_m * math.radians(a_deg) / 2.0
        left_m, right_m = d - half_diff, d + half_diff
        if self.truncation == "drop" and self._command is not None and dt_s > 0:
            # Pull the model toward what the report allowed, so a wrong ramp assumption cannot persist.
            self._model_mps = [left_m / dt_s, right_m / dt_s]
        return left_m, right_m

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
