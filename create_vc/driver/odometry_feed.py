"""Hands every sensor reading to the odometry with the right time interval (the driver's side of odometry.py).

Consecutive stream frames are one OI cycle apart on the robot, so their interval is taken as exactly one
stream period whatever their arrival jitter or batching on the host; any other reading (a one-shot read,
the first frame after a (re)start) uses the clock time since the last reading. While a Create 1 stream
dead-reckons between counter reads (create1_counters.py), frames without 19/20 advance the prediction by
the clock's time, so a lost frame loses no time from the prediction the next read is compared with.
"""

from __future__ import annotations

from create_vc.driver.clock import Clock
from create_vc.driver.frames import shows_contact
from create_vc.driver.modes import ModeReader
from create_vc.driver.odometry import Odometry
from firmware_protocol.models import Mode

#: Create 1's distance and angle counters (packets 19, 20): every read resets them on the robot.
ODOMETRY_IDS = (19, 20)


class OdometryFeed:
    """The odometry's clock: when it last took a reading, and when 19/20 were last read."""

    def __init__(self, odometry: Odometry, clock: Clock, modes: ModeReader, period_s: float) -> None:
        self.odometry = odometry
        self.clock = clock
        self.modes = modes
        self.period_s = period_s
        #: Clock time of the last reading fed to the odometry (None: none yet).
        self.time_s: float | None = None
        #: The last reading was a frame of the running stream (so the next one is a period later).
        self.frames_consecutive = False
        #: Clock time 19 / 20 were last read (the robot reset them then).
        self.counters_read_s: dict[int, float] = {}
        #: Create 1 sparse polling is on: stream frames without 19/20 dead-reckon from the commands.
        self.dead_reckon_frames = False

    def absorb(
        self, values: dict[int, int], time_s: float | None = None, *, read_time_s: float | None = None
    ) -> dict[int, int]:
        """Feed one reading: a stream frame stamped ``time_s``, or a one-shot read (then ``time_s`` is None;
        ``read_time_s`` overrides the clock's time for a read stamped on the robot's tick grid)."""
        stream_frame = time_s is not None
        now = self.clock.now() if time_s is None else time_s
        if read_time_s is not None:
            now = read_time_s
        for pid in ODOMETRY_IDS:
            if pid in values:
                self.counters_read_s[pid] = now
        if 35 in values:
            # One-shot replies carry no checksum: a lone corrupted 4 must not latch the +1 mode workaround
            # (stream frames were decoded, checksummed, by the stream reader already).
            mode = self.modes.decode(values[35], checked=stream_frame)
            if mode in (Mode.OFF, Mode.PASSIVE):
                # The firmware stops the wheels in Passive; the report shows it has happened already.
                if self.odometry.wheels_moving:  # at the firmware's deceleration, not the wheel model's
                    self.odometry.slipped()
                self.odometry.command(0.0, 0.0, immediate=True)
        if stream_frame and shows_contact(values):
            # A checksummed frame shows a contact: the open Create 1 intervals teach the gains nothing
            # (Odometry.slipped; a one-shot reply has no checksum, so it is no grounds for this).
            self.odometry.slipped()
        uses = Odometry.uses(values)
        dead_reckon = stream_frame and self.dead_reckon_frames and not uses
        if uses or dead_reckon:
            if stream_frame and self.frames_consecutive and not dead_reckon:
                dt = self.period_s
            else:
                dt = 0.0 if self.time_s is None else max(now - self.time_s, 0.0)
            if uses:
                self.odometry.update(values, dt)
            else:  # a Create 1 frame between reads of 19/20
                self.odometry.predict(dt)
            self.time_s = now
            self.frames_consecutive = stream_frame
        return values
