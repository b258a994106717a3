"""The robot profile (robot.yaml): one robot's measured facts, written by `create-vc calibrate`.

A mission says what to do; the profile says what this particular robot is: its model and baud, the
calibrated wheel scales (ground travel per encoder travel) and effective wheel base, the motor
acceleration and link latency where measured, the Create 1 remainder mode, the localization-margin
parameters derived from the calibration residuals, and the date. ``plan``, ``run`` and ``upload`` take
it with ``--robot`` (README "Calibrate your robot").

The file (YAML, a flat mapping; every length in m, time in s, acceleration in m/s²)::

    format: create-vc/robot@1          # required, exactly this
    model: create2                     # required: create1 | create2
    date: "2026-12-17T18:00:00Z"       # required: ISO 8601, when it was measured
    baud: 115200                       # optional: the robot's serial rate
    wheel_scale_left: 1.0123           # required: ground travel / encoder travel, 0.8..1.25
    wheel_scale_right: 0.9987          # required
    wheel_base: 0.2371                 # required: effective axle, within 20 % of the model's
    motor_accel: 1.5                   # optional: measured wheel acceleration
    link_latency: 0.016                # optional: the link's round trip measured at connect
    create1_remainder: drop            # optional, Create 1 only: drop | keep
    margin_base: 0.01                  # required: localization margin m(s) = margin_base + margin_per_m·s
    margin_per_m: 0.004                # required
    uncertainty:                       # optional: one standard deviation of each measured value
      wheel_scale_left: 0.0004
      wheel_scale_right: 0.0004
      wheel_base: 0.0003
      motor_accel: 0.05
    calibration:                       # optional: how it was measured (for the record)
      side: 1.0
      runs: 3
      verified_error: 0.004            # mean final error of the verification pass, m

The loader reports each problem as one line "<file>: <field>: <problem>" (InputError, exit 2), like the
mission loader; the writer writes atomically (create_vc.files.write_text_atomic).
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import yaml

from create_vc.errors import InputError
from create_vc.files import parse_yaml, read_text, write_text_atomic
from create_vc.mission import FieldChecker, Robot, value_kind
from create_vc.safety import DEFAULT_LINK_LATENCY_S, SafetyModel
from firmware_protocol.models import BAUD_CODES
from firmware_protocol.robot_spec import robot_spec

FORMAT = "create-vc/robot@1"
#: A profile is a few hundred bytes; anything near this is not one.
MAX_PROFILE_BYTES = 64 * 1024
#: Wheel scales outside this band are a blocked or broken wheel, not a diameter error (odometry.GAIN_BAND).
SCALE_BAND = (0.8, 1.25)
#: The effective wheel base may differ from the model's axle by this fraction at most.
BASE_BAND = 0.2

Remainder = Literal["drop", "keep"]


@dataclass(frozen=True)
class RobotProfile:
    """One robot's calibration (SI units). ``None``: not measured (the model's default is used)."""

    model: Literal["create1", "create2"]
    date: str
    wheel_scale_left: float
    wheel_scale_right: float
    wheel_base_m: float
    margin_base_m: float
    margin_per_m: float
    baud: int | None = None
    motor_accel_mps2: float | None = None
    link_latency_s: float | None = None
    create1_remainder: Remainder | None = None
    wheel_scale_left_sigma: float | None = None
    wheel_scale_right_sigma: float | None = None
    wheel_base_sigma_m: float | None = None
    motor_accel_sigma_mps2: float | None = None
    calibration_side_m: float | None = None
    calibration_runs: int | None = None
    verified_error_m: float | None = None

    def describe(self) -> str:
        """One line for messages: the values the run applies."""
        text = (
            f"{self.model} profile of {self.date}: wheel scales {self.wheel_scale_left:.4f}/"
            f"{self.wheel_scale_right:.4f}, wheel base {self.wheel_base_m * 1000:.1f} mm"
        )
        if self.motor_accel_mps2 is not None:
            text += f", motor accel {self.motor_accel_mps2:.2f} m/s²"
        return text + f", m(s) = {self.margin_base_m * 1000:.0f} mm + {self.margin_per_m * 100:.2f} % of s"

    def sim_opts(self) -> str:
        """The createsim:// switches that make the simulated robot this robot (``--sim --robot``)."""
        nominal = robot_spec(self.model).wheel_base_m
        parts = [
            f"scale_left={self.wheel_scale_left!r}",
            f"scale_right={self.wheel_scale_right!r}",
            f"base_scale={self.wheel_base_m / nominal!r}",
        ]
        if self.motor_accel_mps2 is not None:
            parts.append(f"accel={self.motor_accel_mps2!r}")
        if self.create1_remainder is not None:
            parts.append(f"remainder={self.create1_remainder}")
        return "&".join(parts)


# ---------------------------------------------------------------------------------------- the schema

# file key -> (dataclass field, required)
_KEYS: dict[str, tuple[str, bool]] = {
    "format": ("", True),
    "model": ("model", True),
    "date": ("date", True),
    "baud": ("baud", False),
    "wheel_scale_left": ("wheel_scale_left", True),
    "wheel_scale_right": ("wheel_scale_right", True),
    "wheel_base": ("wheel_base_m", True),
    "motor_accel": ("motor_accel_mps2", False),
    "link_latency": ("link_latency_s", False),
    "create1_remainder": ("create1_remainder", False),
    "margin_base": ("margin_base_m", True),
    "margin_per_m": ("margin_per_m", True),
    "uncertainty": ("", False),
    "calibration": ("", False),
}
_UNCERTAINTY_KEYS = {
    "wheel_scale_left": "wheel_scale_left_sigma",
    "wheel_scale_right": "wheel_scale_right_sigma",
    "wheel_base": "wheel_base_sigma_m",
    "motor_accel": "motor_accel_sigma_mps2",
}
_CALIBRATION_KEYS = {
    "side": "calibration_side_m",
    "runs": "calibration_runs",
    "verified_error": "verified_error_m",
}


class _Check(FieldChecker):
    """The mission loader's checks, with the profile's key lists and numbers within a band."""

    def keys(self, value: object, path: str, keys: list[str], required: list[str]) -> dict[str, Any]:
        return self.mapping(value, path, {key: key in required for key in keys})

    def ranged(self, value: object, path: str, lo: float, hi: float, *, open_lo: bool = False) -> float:
        number = self.number(value, path)
        if number < lo or number > hi or (open_lo and number == lo):
            bracket = "(" if open_lo else "["
            raise self.fail(path, f"must be in {bracket}{lo:g}, {hi:g}], got {number:g}")
        return number


def profile_from_dict(data: object, source: str = "<memory>") -> RobotProfile:
    """Validate a parsed robot.yaml; InputError "<source>: <field>: <problem>" on the first problem."""
    check = _Check(source)
    required = [key for key, (_, req) in _KEYS.items() if req]
    raw = check.keys(data, "", list(_KEYS), required)
    if raw["format"] != FORMAT:
        raise check.fail("format", f"expected {FORMAT!r}, got {value_kind(raw['format'])}")
    model = raw["model"]
    if model not in ("create1", "create2"):
        raise check.fail("model", f"expected create1 or create2, got {value_kind(model)}")
    values: dict[str, Any] = {"model": model}
    date = raw["date"]
    if isinstance(date, (_dt.date, _dt.datetime)):  # YAML reads an unquoted timestamp as one
        date = date.isoformat()
    if not isinstance(date, str):
        raise check.fail("date", f"expected an ISO 8601 date, got {value_kind(date)}")
    try:
        _dt.datetime.fromisoformat(date.replace("Z", "+00:00"))
    except ValueError:
        raise check.fail(
            "date", f"expected an ISO 8601 date such as 2026-12-17T18:00:00Z, got {date!r}"
        ) from None
    values["date"] = date
    baud = raw.get("baud")
    if baud is not None:
        rates = sorted(BAUD_CODES.values())
        if isinstance(baud, bool) or not isinstance(baud, int) or baud not in rates:
            expected = f"expected an OI rate ({', '.join(map(str, rates))})"
            raise check.fail("baud", f"{expected}, got {value_kind(baud)}")
        values["baud"] = baud
    for key in ("wheel_scale_left", "wheel_scale_right"):
        values[key] = check.ranged(raw[key], key, *SCALE_BAND)
    nominal = robot_spec(model).wheel_base_m
    values["wheel_base_m"] = check.ranged(
        raw["wheel_base"],
        "wheel_base",
        round(nominal * (1 - BASE_BAND), 4),
        round(nominal * (1 + BASE_BAND), 4),
    )
    if raw.get("motor_accel") is not None:
        values["motor_accel_mps2"] = check.ranged(raw["motor_accel"], "motor_accel", 0.05, 20.0)
    if raw.get("link_latency") is not None:
        values["link_latency_s"] = check.ranged(raw["link_latency"], "link_latency", 0.0, 1.0)
    remainder = raw.get("create1_remainder")
    if remainder is not None:
        if remainder not in ("drop", "keep"):
            raise check.fail("create1_remainder", f"expected drop or keep, got {value_kind(remainder)}")
        if model != "create1":
            raise check.fail("create1_remainder", "applies to a create1 only; remove it")
        values["create1_remainder"] = remainder
    values["margin_base_m"] = check.ranged(raw["margin_base"], "margin_base", 0.0, 1.0)
    values["margin_per_m"] = check.ranged(raw["margin_per_m"], "margin_per_m", 0.0, 0.5)
    if raw.get("uncertainty") is not None:
        sigmas = check.keys(raw["uncertainty"], "uncertainty", list(_UNCERTAINTY_KEYS), [])
        for key, value in sigmas.items():
            values[_UNCERTAINTY_KEYS[key]] = check.ranged(value, f"uncertainty.{key}", 0.0, 1.0)
    if raw.get("calibration") is not None:
        record = check.keys(raw["calibration"], "calibration", list(_CALIBRATION_KEYS), [])
        for key, value in record.items():
            path = f"calibration.{key}"
            if key == "runs":
                if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 100:
                    raise check.fail(path, f"expected a whole number 1..100, got {value_kind(value)}")
                values["calibration_runs"] = value
            else:
                values[_CALIBRATION_KEYS[key]] = check.ranged(value, path, 0.0, 100.0)
    return RobotProfile(**values)


def profile_to_dict(profile: RobotProfile) -> dict[str, Any]:
    """The file's mapping (``profile_from_dict`` reads it back to an equal profile)."""
    data: dict[str, Any] = {"format": FORMAT, "model": profile.model, "date": profile.date}
    if profile.baud is not None:
        data["baud"] = profile.baud
    data["wheel_scale_left"] = profile.wheel_scale_left
    data["wheel_scale_right"] = profile.wheel_scale_right
    data["wheel_base"] = profile.wheel_base_m
    if profile.motor_accel_mps2 is not None:
        data["motor_accel"] = profile.motor_accel_mps2
    if profile.link_latency_s is not None:
        data["link_latency"] = profile.link_latency_s
    if profile.create1_remainder is not None:
        data["create1_remainder"] = profile.create1_remainder
    data["margin_base"] = profile.margin_base_m
    data["margin_per_m"] = profile.margin_per_m
    sigmas = {
        key: getattr(profile, field)
        for key, field in _UNCERTAINTY_KEYS.items()
        if getattr(profile, field) is not None
    }
    if sigmas:
        data["uncertainty"] = sigmas
    record = {
        key: getattr(profile, field)
        for key, field in _CALIBRATION_KEYS.items()
        if getattr(profile, field) is not None
    }
    if record:
        data["calibration"] = record
    return data


def load_profile(path: str | Path) -> RobotProfile:
    """Read and validate robot.yaml; InputError naming the file and the field on any problem."""
    source = str(path)
    text = read_text(path, "robot profile", MAX_PROFILE_BYTES)
    data = parse_yaml(text, source, "robot profile")
    if data is None:
        raise InputError(f"{source}: empty file; expected a robot profile written by create-vc calibrate")
    return profile_from_dict(data, source)


def save_profile(profile: RobotProfile, path: str | Path) -> None:
    """Write robot.yaml atomically (a temp file beside it, then rename): never half-written."""
    text = "# robot profile written by create-vc calibrate; see create_vc/robot_profile.py\n"
    text += yaml.safe_dump(profile_to_dict(profile), sort_keys=False)
    write_text_atomic(path, text, "robot profile")


def default_profile(model: str) -> RobotProfile:
    """The nominal robot (spec geometry, unit scales) with the safety model's conservative margin."""
    from create_vc.safety import DEFAULT_MARGIN_BASE_M, DEFAULT_MARGIN_PER_M

    spec = robot_spec(model)
    return RobotProfile(
        model=spec.model.value,  # type: ignore[arg-type]
        date="1970-01-01T00:00:00Z",
        wheel_scale_left=1.0,
        wheel_scale_right=1.0,
        wheel_base_m=spec.wheel_base_m,
        margin_base_m=DEFAULT_MARGIN_BASE_M,
        margin_per_m=DEFAULT_MARGIN_PER_M,
    )


def safety_model(robot: Robot, profile: RobotProfile | None) -> SafetyModel:
    """The robot's safety model: the measured latency and localization margin of ``profile``, or without
    one the conservative defaults of ``SafetyModel.for_robot`` (an uncalibrated robot)."""
    if profile is None:
        return SafetyModel.for_robot(robot)
    latency = profile.link_latency_s if profile.link_latency_s is not None else DEFAULT_LINK_LATENCY_S
    model = SafetyModel.for_robot(robot, link_latency_s=latency)
    return replace(model, margin_base_m=profile.margin_base_m, margin_per_m=profile.margin_per_m)


def check_profile_model(profile: RobotProfile, model: str, source: str) -> None:
    """InputError when the profile was measured on another model than the one being driven."""
    if profile.model != model:
        raise InputError(
            f"{source}: model: the profile is for a {profile.model}, but this is a {model}; "
            f"pass --model {profile.model} or calibrate this robot"
        )
