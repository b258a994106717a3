"""Create 1's sparse reads of its distance and angle counters (packets 19/20) while a stream runs.

Create 1 reports no encoders, only 19/20, integers since the last read that the firmware truncates
(odometry.py). Its default stream carries no 19/20, since 15 ms reads would hide slow turns; instead,
while streaming, 19 is queried every ``odometry_read_s`` (default 0.5 s) and 20 every ``angle_read_s``
(default 3 s), each varied over 0.75..1.25 of itself, together with every packet of the stream, and that
reply is handed out as a frame of its own (``SensorFrame.queried``), so the safety packets are never
silent for long (at most 35 ms between frames on the simulator, plus the link's one-way latency). Between
reads the odometry dead-reckons each frame from the commands. A reply that is short or implausible (a
Query List reply has no checksum) is not used: its interval keeps the prediction. A stream that includes
19/20 (or a group holding them) is read every frame instead; ``odometry_read_s=0`` turns the queries off.
A stream start first reads 19/20 once, so counts from before the first command are only a baseline.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from create_vc.driver.frames import SensorFrame
from create_vc.driver.odometry import Odometry
from create_vc.driver.odometry_feed import ODOMETRY_IDS, OdometryFeed
from create_vc.driver.stream_reader import BITS_PER_BYTE, StreamReader
from firmware_protocol import commands
from firmware_protocol.models import Model
from firmware_protocol.packets import reply_size
from firmware_protocol.sensors import decode_query

#: Create 1: read distance/angle (19/20) this often while streaming (s). Longer reads bound the hidden
#: drift better (1 degree per read) but leave longer stretches to the prediction. The angle, whose
#: truncation hides a slow turn, is read less often than the distance (``angle_read_s``).
ODOMETRY_READ_S = 0.5
ANGLE_READ_S = 3.0
#: With "drop" the angle is read when the odometry's gain set says a read would tell something
#: (``Create1Counters._angle_wanted``), and at least this often (s).
ANGLE_READ_MAX_S = 20.0
#: Where on the tick grid a read's counters end, relative to a frame's arrival stamp (s). The robot's
#: exact instant is not observable from the host; -2 ms was chosen on the simulator, where it leaves the
#: perfect-wheel missions within 4 mm (0 ms: up to 11 mm; no grid at all: up to 18 mm).
READ_STAMP_OFFSET_S = -0.002
#: A queried 19/20 beyond what wheels at this speed (m/s) could do, plus a margin, is taken as corrupt.
_PLAUSIBLE_WHEEL_MPS = 0.8
#: Groups whose replies hold 19/20 (Create 1): a stream naming them reads the counters every frame.
_GROUPS_WITH_COUNTERS = (1, 2, 6)
#: Golden-ratio step of the read-interval sequence (deterministic, evenly spread over [0, 1)).
_GOLDEN_STEP = 0.6180339887498949


class Create1Counters:
    """When to query 19/20 during a Create 1 stream, and how a reply becomes a frame and an odometry read."""

    def __init__(
        self,
        model: Model,
        odometry: Odometry,
        feed: OdometryFeed,
        odometry_read_s: float,
        angle_read_s: float,
    ) -> None:
        self.model = model
        self.odometry = odometry
        self.feed = feed
        self.clock = feed.clock
        self.odometry_read_s = odometry_read_s
        self.angle_read_s = angle_read_s
        self._due_s: float | None = None  # next query of 19/20 (None: none while this stream runs)
        self._angle_due_s = 0.0  # the next read that includes 20
        self._phase = [0.0, 0.0]
        #: Queries of 19/20 used / rejected while streaming.
        self.reads = 0
        self.rejected = 0

    @property
    def due_s(self) -> float | None:
        return self._due_s

    @due_s.setter
    def due_s(self, value: float | None) -> None:
        self._due_s = value
        self.feed.dead_reckon_frames = value is not None

    def wanted(self, stream_ids: Sequence[int]) -> bool:
        """Whether a stream of ``stream_ids`` needs the sparse queries (Create 1, on, no 19/20 of its own)."""
        return (
            self.model is Model.CREATE1
            and self.odometry_read_s > 0
            and not any(pid in stream_ids for pid in (*ODOMETRY_IDS, *_GROUPS_WITH_COUNTERS))
        )

    def arm(self, stream: StreamReader, sparse: bool) -> None:
        """Before a stream starts: read 19/20 once if ``sparse`` and schedule the first reads."""
        if sparse:
            self._start_interval(stream)
        self.due_s = self.clock.now() + self._next_interval(0) if sparse else None
        self._angle_due_s = self.clock.now() + self._next_interval(1)

    def disarm(self) -> None:
        self.due_s = None

    def is_due(self, now_s: float) -> bool:
        return self._due_s is not None and now_s >= self._due_s

    def _start_interval(self, stream: StreamReader) -> None:
        """Read 19/20 so the first interval starts now.

        Counts from before any command (since power-on, a robot pushed by hand) are a baseline only.
        """
        ids = list(ODOMETRY_IDS)
        size = sum(reply_size(self.model, pid) for pid in ids)
        data = stream.exchange(commands.query_list(self.model, ids), size, f"Query List {ids}")
        if self.odometry.commanded:
            self.feed.absorb(decode_query(self.model, ids, data))
        else:
            self.feed.time_s = self.clock.now()
            self.feed.counters_read_s = dict.fromkeys(ODOMETRY_IDS, self.feed.time_s)

    def read(self, stream: StreamReader, baud: int) -> None:
        """Query 19 (and 20 when due) with every packet of the stream; the reply becomes a frame."""
        angle = self._angle_wanted()
        counters = ODOMETRY_IDS if angle else ODOMETRY_IDS[:1]
        ids = [*stream.stream_ids, *counters]
        size = sum(reply_size(self.model, pid) for pid in ids)
        data = stream.exchange(commands.query_list(self.model, ids), size, "Query List", allow_short=True)
        now = self.clock.now()
        self.due_s = now + self._next_interval(0)
        if angle:
            adaptive = self.odometry.angle_uncertainty_units() is not None
            stretch = ANGLE_READ_MAX_S / self.angle_read_s if adaptive else 1.0
            self._angle_due_s = now + self._next_interval(1) * stretch
        # The robot's counters move at its 15 ms ticks: the reply holds the motion up to the last tick
        # before the query was served. The read is stamped on the robot's tick grid (the stream
        # reader follows it through USB batching), or the interval would claim up to a tick of motion
        # that belongs to the next one; the stamp is in the host's clock, as the commands are.
        stamp = now
        if stream.tick_s is not None:
            period = stream.period_s
            # Served when its first byte left the robot: a transmit time ago, or, through a USB adapter
            # that batches, a batch ago (a short reply's first byte opens the batch that releases it).
            served = now - max(size * BITS_PER_BYTE / baud, stream.rx_batch_s)
            ticks = math.floor((served - stream.tick_s) / period + 1e-6)
            stamp = stream.tick_s + ticks * period + stream.frame_bytes * BITS_PER_BYTE / baud
            stamp = min(now, stamp + READ_STAMP_OFFSET_S)
        feed = self.feed
        dt = 0.0 if feed.time_s is None else max(stamp - feed.time_s, 0.0)
        since = {pid: now - feed.counters_read_s.get(pid, now) for pid in counters}
        values = decode_query(self.model, ids, data) if len(data) == size else None
        bad = (
            counters
            if values is None
            else tuple(p for p in counters if not self._plausible(p, values[p], since[p]))
        )
        last_mode = stream.mode_raw
        if values is not None and last_mode is not None and 35 in values and values[35] != last_mode:
            bad = counters  # the reply (no checksum) disagrees with the last checksummed frame: corrupt
        if bad:
            self.rejected += 1
            self.odometry.skip_read(dt, bad)  # the robot reset those counters: keep the prediction
            feed.time_s = stamp
            feed.frames_consecutive = False
            for pid in bad:
                feed.counters_read_s[pid] = now
        if values is None:
            return
        self.reads += 1
        # Only the counters feed the odometry: the reply's copies of the safety packets (mode, bumps,
        # cliffs) have no checksum, so they are no grounds for any decision (the executive skips them).
        feed.absorb({pid: values[pid] for pid in counters if pid not in bad}, read_time_s=stamp)
        pose = self.odometry.pose
        stream.push(
            SensorFrame(time_s=now, values=values, mode_offset=feed.modes.offset, queried=True, pose=pose)
        )

    def _angle_wanted(self) -> bool:
        """Whether this read includes 20: when the heading the odometry's gain set still allows has grown
        to about a degree since the last read (its threshold varied over 0.75..1.25 like the intervals),
        at least every ``ANGLE_READ_MAX_S``; with "keep" (no gain set), every ``angle_read_s``.

        A fixed 3 s schedule lets a turn the tracking loop has mostly offset stay inside the (-1, 1)
        degree a 0 report allows read after read, so a residual gain error is never seen and the
        heading drifts (0.2 degree/m under a 3 % motor mismatch, results/bench_execution.md, issue 13).
        """
        now = self.clock.now()
        spread = self.odometry.angle_uncertainty_units()
        if spread is None:
            return now >= self._angle_due_s
        return spread >= 0.75 + 0.5 * self._phase[1] or now >= self._angle_due_s

    def _next_interval(self, which: int) -> float:
        """The distance (0) or angle (1) read interval, varied over 0.75..1.25 of its setting by a
        golden-ratio sequence (deterministic).

        Steady motion over equal intervals would leave the same truncated fraction in every read; varied
        intervals spread the fractions, so the odometry's gain fit averages them out instead of keeping
        the same bias.
        """
        self._phase[which] = (self._phase[which] + _GOLDEN_STEP) % 1.0
        base = self.odometry_read_s if which == 0 else self.angle_read_s
        return base * (0.75 + 0.5 * self._phase[which])

    def _plausible(self, packet: int, value: int, since_s: float) -> bool:
        """Whether a queried 19 (mm) or 20 (degrees) is within what the wheels could do in ``since_s``."""
        reach_m = _PLAUSIBLE_WHEEL_MPS * since_s + 0.02
        if packet == 19:
            return abs(value) <= reach_m * 1000.0
        return abs(value) <= math.degrees(2.0 * reach_m / self.odometry.wheel_base_m)
