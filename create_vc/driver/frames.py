"""What the driver hands out from the sensor stream: timestamped decoded frames and stream statistics."""

from __future__ import annotations

from dataclasses import dataclass, field

from firmware_protocol.models import Mode
from firmware_protocol.sensors import BumpsWheelDrops

_CLIFF_IDS = (9, 10, 11, 12)


def shows_contact(values: dict[int, int]) -> bool:
    """Whether one frame's values show a bump, a wheel drop or a cliff (OI packets 7 and 9-12)."""
    bumps = BumpsWheelDrops.from_raw(values.get(7, 0))
    return bumps.any_bump or bumps.any_drop or _shows_cliff(values)


def _shows_cliff(values: dict[int, int]) -> bool:
    return any(values.get(pid, 0) for pid in _CLIFF_IDS)


@dataclass(frozen=True)
class SensorFrame:
    """One valid stream frame: packet id -> value, stamped with the clock time it was parsed.

    ``mode_offset`` is the driver's correction for firmware that reports packet 35 one too high
    (see create_vc.driver.modes); ``mode`` applies it. ``queried`` marks a Create 1 odometry read's
    reply (the stream's packets plus 19/20, from a Query List: no checksum) handed out between frames.
    ``pose`` is the odometry pose (x m, y m, heading rad) right after this frame was applied to it: the
    pose *at this frame*. Frames are applied as their bytes arrive, so when several are handed out later
    (a USB batch, the frames that came in while a Create 1 query paused the stream) the odometry is
    already past the earlier ones; a caller judging motion between frames uses this, not the live pose.
    None for a frame built without odometry.
    """

    time_s: float
    values: dict[int, int]
    mode_offset: int = field(default=0, repr=False)
    queried: bool = False
    pose: tuple[float, float, float] | None = None

    @property
    def bumps(self) -> BumpsWheelDrops:
        """Packet 7 as flags (all False if the stream does not carry it)."""
        return BumpsWheelDrops.from_raw(self.values.get(7, 0))

    @property
    def cliff(self) -> bool:
        """True if any of the cliff sensors 9..12 in the frame sees a cliff."""
        return _shows_cliff(self.values)

    @property
    def wheel_drop(self) -> bool:
        """True if packet 7 reports any wheel (or, on Create 1, the caster) dropped."""
        return self.bumps.any_drop

    @property
    def mode(self) -> Mode | None:
        """The OI mode (packet 35) corrected for the +1 firmware quirk; None if absent or invalid."""
        raw = self.values.get(35)
        if raw is None:
            return None
        if raw == 0:
            return Mode.OFF
        corrected = raw - self.mode_offset
        return Mode(corrected) if 0 <= corrected <= 3 else None


@dataclass(frozen=True)
class StreamStats:
    """Stream health since the Create connected: valid frames, rejected (corrupt) frames, garbage bytes."""

    frames: int = 0
    corrupt_frames: int = 0
    bytes_skipped: int = 0
