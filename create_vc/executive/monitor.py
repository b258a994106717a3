"""Fault checks on each sensor frame and odometry update: what must stop the robot at once, and why.

Each check returns a StopReason or None. The loop stops the wheels on the first reason and ends the run
with exit code 1, naming the reason and where it happened.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from create_vc.geometry import wrap_angle
from firmware_protocol.robot_spec import MAX_WHEEL_SPEED_MPS, STREAM_PERIOD_S

#: The firmware's wheel speed limit (m/s) bounds how far the robot can honestly move between frames.
_WHEEL_MAX_MPS = MAX_WHEEL_SPEED_MPS


@dataclass(frozen=True)
class StopReason:
    """Why a run stopped early: a short code for logs and tests, and a human detail."""

    code: str  # bump | cliff | wheel_drop | mode | stream | odometry_jump | stalled | interrupted | ...
    detail: str

    def __str__(self) -> str:
        return self.detail


def frame_fault(frame: Any, expected_mode: Any) -> StopReason | None:
    """A bump, wheel drop, cliff or unexpected OI mode in one sensor frame (driver SensorFrame)."""
    bumps = frame.bumps
    if bumps.any_bump:
        side = (
            "left and right"
            if bumps.bump_left and bumps.bump_right
            else ("left" if bumps.bump_left else "right")
        )
        return StopReason("bump", f"bump ({side} bumper)")
    if frame.wheel_drop:
        return StopReason("wheel_drop", "wheel drop")
    if frame.cliff:
        return StopReason("cliff", "cliff sensor")
    mode = frame.mode
    if 35 in frame.values and mode != expected_mode:
        name = getattr(mode, "name", None) or f"invalid report {frame.values.get(35)}"
        return StopReason(
            "mode", f"unexpected OI mode {name} (expected {getattr(expected_mode, 'name', expected_mode)})"
        )
    return None


def odometry_jump(
    previous: tuple[float, float, float],
    current: tuple[float, float, float],
    dt_s: float,
    wheel_base_m: float,
) -> StopReason | None:
    """An odometry step no real wheel motion can make in ``dt_s``: corrupt encoder data or a lost frame run.

    The bound is twice what the firmware's 0.5 m/s wheels could do in the interval, plus 1 cm / 0.05 rad.
    """
    dt = max(dt_s, STREAM_PERIOD_S)
    moved = math.hypot(current[0] - previous[0], current[1] - previous[1])
    turned = abs(wrap_angle(current[2] - previous[2]))
    max_move = 2.0 * _WHEEL_MAX_MPS * dt + 0.01
    max_turn = 2.0 * (2.0 * _WHEEL_MAX_MPS / wheel_base_m) * dt + 0.05
    if moved > max_move or turned > max_turn:
        return StopReason(
            "odometry_jump",
            f"odometry jump ({moved * 1000:.0f} mm, {math.degrees(turned):.0f}° in {dt * 1000:.0f} ms)",
        )
    return None
