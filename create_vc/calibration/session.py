"""The calibration procedure on a connected robot: calibration pass, fit, verification pass, profile.

1. Calibration pass: ``runs`` rounds of a straight run, a clockwise and a counter-clockwise square
   (paths.py), driven with the odometry's current parameters; after each run the marked point's offset
   is measured (measure.py) and the wheel travel recorded (drive.py).
2. Fit (umbmark.py): wheel scales and wheel base with their uncertainty.
3. Verification pass: one round again with the fitted parameters in the odometry; the remaining error
   of each run (measured mark minus the odometry's own estimate of it) is reported, and the
   localization margin's growth is derived from it (umbmark.margin_per_m).
4. The final parameters are fitted on every run of both passes (the recorded travel does not depend on
   the odometry's parameters, so the verification runs are data too).

Before each run the robot is placed on its start marks (``place``: a person presses Enter, or the
simulator puts it back); each run starts in Safe mode from rest and ends with the verified stop
(driver/stop.py) and Passive, so the robot may be picked up between runs. The caller owns the
connection and the verified stop on every exit path (cli/calibrate.py).
"""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Callable
from dataclasses import dataclass

from create_vc.calibration.drive import CalibrationStop, drive_path
from create_vc.calibration.measure import Measure, Offset
from create_vc.calibration.motor import MotorFit, measure_motor_accel
from create_vc.calibration.paths import CalibrationPath, motor_path, square_path, straight_path
from create_vc.calibration.umbmark import Estimate, Run, WheelParams, fit, margin_per_m
from create_vc.driver.odometry import Pose2D
from create_vc.driver.stop import verified_stop
from create_vc.errors import DeviceError
from create_vc.robot_profile import RobotProfile
from create_vc.safety import DEFAULT_MARGIN_BASE_M
from firmware_protocol.models import Mode
from firmware_protocol.robot_spec import robot_spec


@dataclass(frozen=True)
class RunRecord:
    """One run as driven and measured: the odometry's own end estimate of the mark and the measurement."""

    path: CalibrationPath
    run: Run
    odometry_offset_m: tuple[float, float]

    @property
    def error_m(self) -> float:
        """How far the measured mark is from where the odometry put it."""
        fx, fy = self.run.offset_m
        ox, oy = self.odometry_offset_m
        return math.hypot(fx - ox, fy - oy)


@dataclass(frozen=True)
class CalibrationResult:
    profile: RobotProfile
    first: Estimate
    final: Estimate
    calibration_runs: tuple[RunRecord, ...]
    verification_runs: tuple[RunRecord, ...]
    motor: MotorFit | None = None


def mark_ahead_m(model: str) -> float:
    """The marked point (front of the bumper) is half the body diameter ahead of the axle centre."""
    return robot_spec(model).body_diameter_m / 2.0


def drive_and_measure(
    create: object,
    path: CalibrationPath,
    number: int,
    measure: Measure,
    place: Callable[[CalibrationPath, int], None],
    *,
    interrupted: Callable[[], str | None] | None = None,
    say: Callable[[str], None] = lambda _line: None,
) -> RunRecord:
    """One run from rest on the start marks: Safe, drive, verified stop, Passive, measure."""
    place(path, number)
    create.safe()  # type: ignore[attr-defined]
    _flush_counters(create)  # counts from before the run (a wheel turned by hand) belong to no run
    create.odometry.reset(Pose2D(0.0, 0.0, 0.0))  # type: ignore[attr-defined]
    create.start_stream()  # type: ignore[attr-defined]
    say(f"run {number}: {path.describe()}")
    travel = drive_path(create, path, expected_mode=Mode.SAFE, interrupted=interrupted, progress=say)
    check = verified_stop(create)
    if not check.confirmed:
        raise DeviceError(
            f"the stop after run {number} could not be confirmed (tried: {check.describe()}); "
            "the robot may still be moving: switch it off"
        )
    _flush_counters(create)  # a Create 1's last distance and angle since its last read close the run
    pose = create.pose  # type: ignore[attr-defined]
    if create.streaming:  # type: ignore[attr-defined]
        create.stop_stream()  # type: ignore[attr-defined]
    create.passive()  # type: ignore[attr-defined]
    model = create.model.value  # type: ignore[attr-defined]
    r = mark_ahead_m(model)
    odometry_offset = (
        pose.x_m + r * math.cos(pose.heading_rad) - r,
        pose.y_m + r * math.sin(pose.heading_rad),
    )
    offset: Offset = measure(path, number)
    run = Run(path.kind, travel, (offset.forward_m, offset.left_m), r)
    return RunRecord(path, run, odometry_offset)


def _latency(create: object) -> float | None:
    """The link's round trip measured at connect (s, to 0.1 ms), or None if it was not measured."""
    rtt = getattr(create, "link_latency_s", None)
    return round(float(rtt), 4) if isinstance(rtt, (int, float)) and math.isfinite(rtt) else None


def _flush_counters(create: object) -> None:
    """Create 1: read distance and angle (19, 20) now, so that the odometry gets every count of this run
    and the firmware's counters start the next run at zero (they count until read; OI spec, packets 19
    and 20). Done while the stream runs, if it does: the driver's one-shot read pauses it and drains the
    frames in flight (stream_reader.py). Create 2's encoders are cumulative: nothing to flush."""
    if create.model.value == "create1":  # type: ignore[attr-defined]
        create.query([19, 20])  # type: ignore[attr-defined]


def motor_test(
    create: object,
    place: Callable[[CalibrationPath, int], None],
    *,
    interrupted: Callable[[], str | None] | None = None,
    say: Callable[[str], None] = lambda _line: None,
) -> MotorFit:
    """The motor test from rest (motor.py): Safe, the speed step, verified stop, Passive."""
    path = motor_path()
    place(path, 0)
    create.safe()  # type: ignore[attr-defined]
    say(path.describe())
    fit = measure_motor_accel(create, interrupted=interrupted)
    check = verified_stop(create)
    if not check.confirmed:
        raise DeviceError(
            f"the stop after the motor test could not be confirmed (tried: {check.describe()}); "
            "the robot may still be moving: switch it off"
        )
    if create.streaming:  # type: ignore[attr-defined]
        create.stop_stream()  # type: ignore[attr-defined]
    create.passive()  # type: ignore[attr-defined]
    return fit


def calibrate(
    create: object,
    *,
    side_m: float,
    runs: int,
    measure: Measure,
    place: Callable[[CalibrationPath, int], None],
    interrupted: Callable[[], str | None] | None = None,
    say: Callable[[str], None] = lambda _line: None,
    remainder: str | None = None,
    motor: bool = True,
) -> CalibrationResult:
    """The whole procedure (module docstring) on a connected ``create``; the profile it measured.

    ``motor``: run the motor test first (motor.py) and record the motor acceleration."""
    motor_fit = motor_test(create, place, interrupted=interrupted, say=say) if motor else None
    odometry = create.odometry  # type: ignore[attr-defined]
    if motor_fit is not None:  # the odometry's wheel model (its Create 1 prediction) uses it from now on
        odometry.wheel_accel_mps2 = motor_fit.accel_mps2
    model = create.model.value  # type: ignore[attr-defined]
    current = WheelParams(odometry.left_scale, odometry.right_scale, odometry.wheel_base_m)
    paths = [straight_path(side_m), square_path(side_m, clockwise=True), square_path(side_m, clockwise=False)]
    records: list[RunRecord] = []
    number = 0
    for _ in range(runs):
        for path in paths:
            number += 1
            records.append(
                drive_and_measure(create, path, number, measure, place, interrupted=interrupted, say=say)
            )
    first = fit([r.run for r in records], current)
    say(
        "calibration pass: wheel scales "
        f"{first.params.scale_left:.4f} ± {first.sigma.scale_left:.4f} (left), "
        f"{first.params.scale_right:.4f} ± {first.sigma.scale_right:.4f} (right), wheel base "
        f"{first.params.wheel_base_m * 1000:.1f} ± {first.sigma.wheel_base_m * 1000:.1f} mm"
    )
    odometry.left_scale, odometry.right_scale = first.params.scale_left, first.params.scale_right
    odometry.wheel_base_m = first.params.wheel_base_m
    verification: list[RunRecord] = []
    for path in paths:
        number += 1
        verification.append(
            drive_and_measure(create, path, number, measure, place, interrupted=interrupted, say=say)
        )
    final = fit([r.run for r in records + verification], first.params)
    per_m = margin_per_m([r.error_m for r in verification], [r.path.length_m for r in verification])
    date = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat().replace("+00:00", "Z")
    verified = [r.error_m for r in verification]
    profile = RobotProfile(
        model=model,
        date=date,
        wheel_scale_left=round(final.params.scale_left, 6),
        wheel_scale_right=round(final.params.scale_right, 6),
        wheel_base_m=round(final.params.wheel_base_m, 6),
        margin_base_m=DEFAULT_MARGIN_BASE_M,
        margin_per_m=round(per_m, 6),
        baud=create.baud,  # type: ignore[attr-defined]
        # The round trip measured at connect: it bounds frame-to-command delay (SafetyModel.link_shortfall_s).
        link_latency_s=_latency(create),
        create1_remainder=remainder if model == "create1" else None,  # type: ignore[arg-type]
        wheel_scale_left_sigma=round(final.sigma.scale_left, 6),
        wheel_scale_right_sigma=round(final.sigma.scale_right, 6),
        wheel_base_sigma_m=round(final.sigma.wheel_base_m, 6),
        motor_accel_mps2=round(motor_fit.accel_mps2, 4) if motor_fit is not None else None,
        motor_accel_sigma_mps2=round(min(motor_fit.sigma_mps2, 1.0), 4) if motor_fit is not None else None,
        calibration_side_m=side_m,
        calibration_runs=runs,
        verified_error_m=round(sum(verified) / len(verified), 6),
    )
    return CalibrationResult(profile, first, final, tuple(records), tuple(verification), motor_fit)


__all__ = [
    "CalibrationResult",
    "CalibrationStop",
    "RunRecord",
    "calibrate",
    "drive_and_measure",
    "mark_ahead_m",
]
