"""Curvature dithering for Create 2's speed steps: a sigma-delta on the wheel-speed difference.

Create 2's speed controller rounds each wheel to a multiple of ~28.5 mm/s (C2 spec; docs/oi_notes.md §2.2). At
0.2 m/s that quantizes curvature to 0.6 /m: a small steering correction rounds to "straight" and the
lateral error grows until it crosses a step (a ~2 cm limit cycle). Instead the executive picks, each
frame, wheel speeds that are exact step multiples whose difference, accumulated over frames, equals the
requested one (first-order sigma-delta), while the mean is never more than half a step above the
commanded speed, as with plain rounding (second in priority, it averages the commanded speed too). The
braking monitor's half-step reserve therefore still covers it.
"""

from __future__ import annotations

import math

from firmware_protocol import kinematics


class WheelDither:
    """Turns (speed, curvature) into step-multiple wheel speeds whose difference averages the request."""

    def __init__(self, step_mps: float, half_track_m: float) -> None:
        self.step = step_mps
        self.half_track = half_track_m
        self._carry = 0.0  # accumulated difference error, m/s·frame
        self._mean_carry = 0.0  # accumulated mean-speed error (second priority)

    def reset(self) -> None:
        self._carry = self._mean_carry = 0.0

    def wheels(self, speed_mps: float, curvature_per_m: float) -> tuple[float, float]:
        """(left, right) wheel speeds, both multiples of the step."""
        s = self.step
        left, right = kinematics.curvature_wheel_speeds(speed_mps, curvature_per_m, 2.0 * self.half_track)
        # the carried difference error goes half to each wheel
        left, right = left - self._carry / 2.0, right + self._carry / 2.0
        diff = right - left
        mean_target = speed_mps + self._mean_carry
        best: tuple[float, float, float] | None = None
        for ql in (math.floor(left / s) * s, math.ceil(left / s) * s):
            for qr in (math.floor(right / s) * s, math.ceil(right / s) * s):
                mean_error = (ql + qr) / 2.0 - speed_mps
                # never more than half a step fast (the monitor's reserve); up to a step slow is safe
                if mean_error > s / 2.0 + 1e-12 or mean_error < -s - 1e-12:
                    continue
                cost = abs((qr - ql) - diff) + 0.5 * abs((ql + qr) / 2.0 - mean_target)
                if best is None or cost < best[0]:
                    best = (cost, ql, qr)
        if best is None:  # cannot happen for finite input (a mixed floor/ceil pair is within s/2)
            ql, qr = round(left / s) * s, round(right / s) * s
        else:
            _, ql, qr = best
        # Keep the carry bounded: a request the steps cannot reach (e.g. near zero speed) must not wind up.
        self._carry = max(-2.0 * s, min(2.0 * s, diff - (qr - ql)))
        self._mean_carry = max(-s, min(s, mean_target - (ql + qr) / 2.0))
        return ql, qr
