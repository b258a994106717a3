"""Every fact about the robot that the code relies on, one frozen ``RobotSpec`` per model.

This is the single source for wheel geometry, wheel and radius limits, the stream period, the Create 2
speed step and the serial rates: the driver, the executive, the script compiler, the simulator and the
planner read these numbers here and keep no copy of their own. Sources are given per field; docs/oi_notes.md
collects them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from firmware_protocol.models import DEFAULT_BAUD, Model, as_model


@dataclass(frozen=True)
class RobotSpec:
    """The published and measured constants of one Create model (SI units; the OI's mm only in names)."""

    model: Model
    #: Axle length (distance between the wheel contact points).
    wheel_base_m: float
    wheel_diameter_m: float
    #: Encoder counts per wheel revolution; None where the model exposes no encoders (Create 1).
    counts_per_rev: float | None
    #: Largest wheel speed the Drive/Drive Direct commands accept (both specs: ±500 mm/s).
    max_wheel_speed_mps: float
    #: Largest Drive radius that is not "straight" (both specs: ±2000 mm).
    max_radius_m: float
    #: How often the OI sends a stream frame (both specs: every 15 ms).
    stream_period_s: float
    #: Wheel speed resolution of the speed controller; 0 where none is documented (Create 1).
    speed_step_mps: float
    #: Serial rate after power-up (C1: 57600; C2: 115200).
    default_baud: int
    #: The other rate the robot may be found at (C1: 19200 by Baud command; C2: 19200 after BRC pulses).
    fallback_baud: int
    #: Outer body diameter (C2 drawing 348.5 mm; C1 spec gives 330 mm).
    body_diameter_m: float
    #: How fast each wheel's speed follows a new command (m/s²). Neither spec gives it; see WHEEL_ACCEL_NOTE.
    wheel_accel_mps2: float = 1.0
    #: Passive-mode inactivity before the robot sleeps (C2 spec: 5 minutes); None: no sleep documented (C1).
    passive_sleep_s: float | None = None

    @property
    def bauds(self) -> tuple[int, ...]:
        """The rates a robot of this model is found at, most likely first: the default, then 19200."""
        return (self.default_baud, self.fallback_baud)

    @property
    def half_track_m(self) -> float:
        """Half the axle length: the lever arm of each wheel about the robot's centre."""
        return self.wheel_base_m / 2.0

    @property
    def mm_per_count(self) -> float | None:
        """Wheel travel per encoder count in mm (C2: π·72/508.8 = 0.4446 mm), None without encoders."""
        if self.counts_per_rev is None:
            return None
        return math.pi * self.wheel_diameter_m * 1000.0 / self.counts_per_rev

    @property
    def max_spin_rate_rad_s(self) -> float:
        """Fastest turn in place: both wheels at the limit, in opposite directions."""
        return self.max_wheel_speed_mps / self.half_track_m


#: Where the default wheel acceleration comes from. Neither OI spec states the speed controller's rate;
#: the script compiler's notes give 0.5-1 m/s² for a real Create 1 (its Wait Distance stops were placed
#: with 1.0 m/s²), and no Create 2 measurement is published, so both models take 1.0 m/s² until a
#: calibration (`create-vc calibrate`, the robot profile's motor acceleration) measures the robot.
WHEEL_ACCEL_NOTE = "no spec value; the compiler's 0.5-1 m/s² Create 1 estimate, upper end"

# Create 1: axle 258 mm from libcreate's CREATE_1 model (the C1 spec gives no dimensions); the wheel
# diameter is taken as the Create 2's 72 mm, unused since C1 reports no wheel counts. Create 2: 235 mm
# axle, 72 mm wheels and 508.8 counts per revolution from the C2 drawing (libcreate issue #35 measured
# 72 mm as right). Both specs: wheels ±500 mm/s, radius ±2000 mm, a stream frame every 15 ms. The C2
# spec: the speed controller moves in steps of about 28.5 mm/s.
_SPECS: dict[Model, RobotSpec] = {
    Model.CREATE1: RobotSpec(
        model=Model.CREATE1,
        wheel_base_m=0.258,
        wheel_diameter_m=0.072,
        counts_per_rev=None,
        max_wheel_speed_mps=0.5,
        max_radius_m=2.0,
        stream_period_s=0.015,
        speed_step_mps=0.0,
        default_baud=DEFAULT_BAUD[Model.CREATE1],
        fallback_baud=19200,
        body_diameter_m=0.330,
        wheel_accel_mps2=1.0,
    ),
    Model.CREATE2: RobotSpec(
        model=Model.CREATE2,
        wheel_base_m=0.235,
        wheel_diameter_m=0.072,
        counts_per_rev=508.8,
        max_wheel_speed_mps=0.5,
        max_radius_m=2.0,
        stream_period_s=0.015,
        speed_step_mps=0.0285,
        default_baud=DEFAULT_BAUD[Model.CREATE2],
        fallback_baud=19200,
        body_diameter_m=0.3485,
        wheel_accel_mps2=1.0,
        passive_sleep_s=300.0,
    ),
}

#: Every rate a Create is found at, most likely first: the two power-on rates (C2, C1), then the 19200
#: that BRC pulses or a button reset leave either model at.
FOUND_BAUDS: tuple[int, ...] = tuple(
    dict.fromkeys(
        [
            _SPECS[Model.CREATE2].default_baud,
            _SPECS[Model.CREATE1].default_baud,
            _SPECS[Model.CREATE2].fallback_baud,
        ]
    )
)


def model_at_baud(baud: int) -> Model | None:
    """The model whose power-on rate ``baud`` is (the handshake is the same on both models; the rate
    tells them apart), or None for a rate that is neither's (19200, for one)."""
    for model, spec in _SPECS.items():
        if spec.default_baud == baud:
            return model
    return None


#: Facts shared by both models, for code that has no model at hand (a planner with no robot yet).
MAX_WHEEL_SPEED_MPS = 0.5
STREAM_PERIOD_S = 0.015


def robot_spec(model: Model | str) -> RobotSpec:
    """The RobotSpec of a model ("create1", "create2" or a Model); ValueError for anything else."""
    return _SPECS[as_model(model)]
