"""Reading OI mode reports (packet 35), with the off-by-one report of some Roomba 6xx firmware corrected.

Some Roomba 6xx firmware reports the mode one too high ("mode 4" is seen; docs/oi_notes.md §5, create_robot
#64, libcreate PR #67). The rule, with ``workaround=None`` (auto, the default):

- a raw report of 4 can only be Full + 1, so it latches the offset at once;
- after a known transition (Start -> Passive, Safe, Full) a report of exactly expected + 1 is suspicious
  but could be a lost command byte, so the driver re-sends the command and reads again; a second
  expected + 1 latches the offset (:meth:`ModeReader.confirm_offset`);
- once latched, every report is corrected by -1, and a raw 0 (never produced by +1 firmware, which
  reports Off as 1) is taken at face value as Off.

``workaround=True`` subtracts 1 always (libcreate's switch); ``False`` never corrects. Raw values above 4
are invalid and return None.
"""

from __future__ import annotations

from firmware_protocol.models import Mode

#: Raw packet 35 values the reader can make sense of: 0..3, and 4 from +1 firmware.
_MAX_RAW = 4


class ModeReader:
    """Turns raw packet 35 values into Modes, learning the +1 offset as described in the module docstring."""

    def __init__(self, workaround: bool | None = None) -> None:
        self.workaround = workaround
        self._offset = 1 if workaround else 0
        self._unchecked_four = False  # the last unchecksummed report was a raw 4

    @property
    def offset(self) -> int:
        """The correction currently applied (0 or 1)."""
        return self._offset

    def decode(self, raw: int, checked: bool = True) -> Mode | None:
        """The corrected mode for a raw report, or None if the value cannot be a mode.

        ``checked``: the report came in a checksummed stream frame. An unchecksummed one (a Query List
        or Sensors reply, where one corrupted byte reads as 4) latches the offset only when the previous
        unchecksummed report was a raw 4 too (two agreeing reads); until then a lone 4 is no mode.
        """
        if not 0 <= raw <= _MAX_RAW:
            return None
        if raw == _MAX_RAW:
            if self.workaround is False:
                return None
            if not checked and self._offset == 0 and not self._unchecked_four:
                self._unchecked_four = True
                return None
            self._offset = 1
        if not checked:
            self._unchecked_four = raw == _MAX_RAW
        if raw == 0:
            return Mode.OFF
        return Mode(raw - self._offset)

    def suspects_offset(self, raw: int, expected: Mode) -> bool:
        """True if, in auto mode with no offset yet, ``raw`` is exactly ``expected`` + 1."""
        return self.workaround is None and self._offset == 0 and raw == int(expected) + 1

    def confirm_offset(self) -> None:
        """Latch the +1 correction after a second consistent expected + 1 report."""
        if self.workaround is None:
            self._offset = 1
