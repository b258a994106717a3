"""Forward-speed gain estimate: how much faster (or slower) the robot really drives than commanded.

A motor or speed-controller gain error (one wheel 3 % fast, say) makes the robot drive faster than the
command, and braking distance grows with v²: at a plan speed on the braking limit, a 1.5 % excess uses
about 3 % more braking distance than the certificate allowed (≈ 4 cm at 0.5 m/s and 0.1 m/s²). The
encoders count the wheels' real rotation, so odometry travel divided by commanded travel measures that
gain; the executive divides its speed command by the estimate, so the robot's real speed is the one the
governor and the braking monitor decided. (The curvature part of a per-wheel mismatch is left to the
tracking feedback.)

The ratio is taken over a sliding window of frames (0.3 s), with the command shifted by one frame of
command-to-motion lag (the frame period plus a typical latency), and only while the command moves smoothly
(no stop, no brake cut), so latency and motor ramps hardly bias it: a lag error of half a frame at the
missions' 0.1 m/s² costs 0.75 mm/s, 0.2 % at 0.4 m/s. The estimate is a first-order low-pass (0.5 s) of
those ratios, clamped to a plausible band; it converges within about a second of driving, while the
speeds are still low. On Create 1 (no encoders; packet 19
is reconciled against the command prediction) the ratio stays near 1, which only means "no correction".
"""

from __future__ import annotations

from collections import deque

#: The estimate never leaves this band: a larger apparent error is a fault (a wall, a stalled wheel),
#: not a gain, and must not be "compensated" by driving faster.
GAIN_BAND = (0.9, 1.1)


class SpeedGain:
    """Running estimate of (real forward speed) / (commanded forward speed), from odometry."""

    def __init__(
        self,
        *,
        window_frames: int = 20,
        lag_frames: int = 1,
        time_constant_s: float = 0.5,
        min_speed_mps: float = 0.05,
        steady_mps: float = 0.05,
    ) -> None:
        self.window = window_frames
        self.lag = lag_frames
        self.time_constant_s = time_constant_s
        self.min_speed_mps = min_speed_mps
        self.steady_mps = steady_mps
        self.gain = 1.0
        self.updates = 0
        # Per frame: the speed requested (before the speed-step dither) and sent in the previous step,
        # and the odometry's forward travel and duration of this frame's interval.
        self._requested: deque[float] = deque(maxlen=window_frames + lag_frames)
        self._sent: deque[float] = deque(maxlen=window_frames + lag_frames)
        self._travel: deque[tuple[float, float]] = deque(maxlen=window_frames)

    def observe(self, travel_m: float, dt_s: float, requested_mps: float, sent_mps: float) -> float:
        """One frame: the odometry's forward travel over ``dt_s``, then the speed requested and sent now.

        Returns the updated estimate.
        """
        self._travel.append((travel_m, dt_s))
        if len(self._sent) == self._sent.maxlen and len(self._travel) == self.window:
            requested = list(self._requested)
            if min(requested) >= self.min_speed_mps and max(requested) - min(requested) <= self.steady_mps:
                # The travel of the last `window` frames answers the commands of `lag` frames earlier.
                commanded = sum(
                    v * dt for v, (_, dt) in zip(list(self._sent)[: self.window], self._travel, strict=True)
                )
                measured = sum(d for d, _ in self._travel)
                if commanded > 0.0:
                    ratio = measured / commanded
                    alpha = min(1.0, dt_s / self.time_constant_s)
                    gain = self.gain + alpha * (ratio - self.gain)
                    self.gain = min(GAIN_BAND[1], max(GAIN_BAND[0], gain))
                    self.updates += 1
        self._requested.append(requested_mps)
        self._sent.append(sent_mps)
        return self.gain

    def reset_window(self) -> None:
        """Forget the window (after a stop or turn in place): the estimate itself is kept."""
        self._requested.clear()
        self._sent.clear()
        self._travel.clear()
