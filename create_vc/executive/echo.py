"""The command echo check: is the robot obeying the command the host sent?

Every stream frame carries what the firmware is executing: packets 39/40 (the last Drive's velocity and
radius) and 41/42 (the last Drive Direct's right and left wheel speeds; OI specs, "Requested Velocity"
to "Requested Left Velocity"). A lost or corrupted host byte makes the firmware misparse a command and
obey speeds the host never sent; nothing else would notice. For a Drive the check compares 39/40, for a
Drive Direct 41/42 (the other pair is firmware-defined and not compared).

A command is in flight for a while after it is written (its bytes, the robot's next 15 ms cycle, the
frame back): frames up to ``in_flight_s`` after a send may still show the previous command. Past that,
a frame that matches neither is a mismatch, and ``persist_frames`` consecutive mismatches are a fault.
Only checksummed stream frames are checked (a Create 1 Query List reply is not).
"""

from __future__ import annotations

from collections.abc import Mapping

from create_vc.driver.motion import DriveCommand
from create_vc.executive.monitor import StopReason
from firmware_protocol.opcodes import Opcode

#: How long after a send a frame may still show the previous command (s): the command's bytes plus the
#: robot's cycle (15 ms) plus the frame's own transmit and the host's read latency, with margin.
IN_FLIGHT_S = 0.05
#: Consecutive mismatching frames (past the flight time) that make a fault: 2 frames = 30 ms.
PERSIST_FRAMES = 2


def obeyed(command: DriveCommand, values: Mapping[int, int]) -> tuple[bool, str] | None:
    """(matches, what the robot obeys) for one frame; None if the frame lacks the packets to tell."""
    if command.opcode == Opcode.DRIVE:
        if 39 not in values or 40 not in values:
            return None
        v, r = values[39], values[40]
        assert command.velocity_mm_s is not None and command.radius_mm is not None
        same = v == command.velocity_mm_s and (r - command.radius_mm) % 65536 == 0
        return same, f"Drive {v} mm/s radius {r} mm"
    if 41 not in values or 42 not in values:
        return None
    right, left = values[41], values[42]
    same = right == command.right_mm_s and left == command.left_mm_s
    return same, f"Drive Direct left {left} right {right} mm/s"


def describe(command: DriveCommand) -> str:
    """A command as the fault message names it."""
    if command.opcode == Opcode.DRIVE:
        return f"Drive {command.velocity_mm_s} mm/s radius {command.radius_mm} mm"
    return f"Drive Direct left {command.left_mm_s} right {command.right_mm_s} mm/s"


class EchoCheck:
    """Compares each frame's 39-42 with the last command sent (and the one before, while in flight)."""

    def __init__(self, in_flight_s: float = IN_FLIGHT_S, persist_frames: int = PERSIST_FRAMES) -> None:
        self.in_flight_s = in_flight_s
        self.persist_frames = persist_frames
        self.last: DriveCommand | None = None
        self.previous: DriveCommand | None = None
        self.sent_at_s = 0.0
        self.mismatches = 0
        self.checked = 0

    def sent(self, command: DriveCommand, now_s: float) -> None:
        """Record a command as written to the robot at ``now_s`` (every send, refreshes included)."""
        if command != self.last:
            self.previous = self.last
            self.last = command
        self.sent_at_s = now_s

    def check(self, values: Mapping[int, int], frame_time_s: float) -> StopReason | None:
        """A StopReason("not_obeying") once the robot persistently obeys another command than sent."""
        if self.last is None:
            return None
        seen = obeyed(self.last, values)
        if seen is None:
            return None
        self.checked += 1
        same, text = seen
        if not same and frame_time_s - self.sent_at_s <= self.in_flight_s:
            if self.previous is None:
                same = True  # the first command still on its way; the robot's state before it is unknown
            else:
                # While in flight the frame may still show the previous command; a frame without that
                # command's packets (a small stream set at a slow baud) cannot tell, so it is no mismatch.
                before = obeyed(self.previous, values)
                same = before is None or before[0]
        if same:
            self.mismatches = 0
            return None
        self.mismatches += 1
        if self.mismatches < self.persist_frames:
            return None
        return StopReason(
            "not_obeying", f"the robot is not obeying: sent {describe(self.last)}, obeying {text}"
        )
