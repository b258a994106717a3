"""The robot's BRC pin (mini-DIN pin 5) as the host's RTS or DTR line drives it: wake, keep awake, 19200.

Sources (docs/oi_notes.md §1): BRC is active low and pulled high. On a Create 2 a falling edge wakes the
sleeping robot and a low pulse restarts its 5-minute Passive sleep count (C2 spec; robotics.SE #10666,
#12846); users on firmware 3.2.6 found pulses did not always restart it (robotics.SE #9684): the
``sleep_brc=0`` switch. Three low pulses of 50-500 ms each, "about 2 s after power-on", switch either
model to 19200 baud (both specs); the simulator does not check the time since power-on, the pessimistic
reading, since users report RTS toggling itself leaving robots at 19200 (docs/oi_notes.md §7.9). The
iRobot cable wires RTS to BRC (pycreate2 and YARC toggle RTS and DTR); an FTDI RTS#/DTR# output is
active low, so the line asserted is BRC low. Closing the port drops the lines (Linux HUPCL): BRC goes
high again.
"""

from __future__ import annotations

from collections.abc import Callable

#: A low pulse that counts toward the 19200 switch lasts this long (s, both specs).
BAUD_PULSE_MIN_S = 0.05
BAUD_PULSE_MAX_S = 0.5
#: Pulses further apart than this (high time, s) start the count again (the specs give no limit).
BAUD_PULSE_GAP_S = 2.0
BAUD_PULSES = 3


class BrcPin:
    """Edges on BRC: ``on_fall(now)`` at each falling edge, ``on_baud_pulses(now)`` after 3 baud pulses."""

    def __init__(
        self,
        on_fall: Callable[[float], None],
        on_baud_pulses: Callable[[float], None] | None,
    ) -> None:
        self.low = False
        self._low_since = 0.0
        self._high_since = 0.0
        self._pulses = 0
        self._on_fall = on_fall
        self._on_baud_pulses = on_baud_pulses
        self.falls = 0

    def set(self, low: bool, now: float) -> None:
        """The pin's level at ``now`` (True: pulled low)."""
        if low == self.low:
            return
        self.low = low
        if low:
            if now - self._high_since > BAUD_PULSE_GAP_S:
                self._pulses = 0
            self._low_since = now
            self.falls += 1
            self._on_fall(now)
            return
        width = now - self._low_since
        self._high_since = now
        if BAUD_PULSE_MIN_S <= width <= BAUD_PULSE_MAX_S:
            self._pulses += 1
            if self._pulses >= BAUD_PULSES and self._on_baud_pulses is not None:
                self._pulses = 0
                self._on_baud_pulses(now)
        else:
            self._pulses = 0
