"""The verified stop: send the stop, see it obeyed in a checksummed stream frame; recover the link if not.

Writing Drive Direct 0 proves nothing: one corrupted host byte can turn a Drive Direct (145) into Baud
(129), leaving the robot at another rate and deaf, or make a Query List count swallow the stops that
follow. So the stop is confirmed only by a stream frame (checksummed) whose requested velocities
(packets 39-42: what the firmware is obeying) are all 0. When no such frame comes, the link is
recovered step by step, each step confirmed the same way:

1. zero bytes to complete any command the firmware may still be reading (a zero completes a Drive or
   Drive Direct as a stop, a Song or Script as empty, and is no opcode on either model; the longest
   command is a Query List of 255 ids), then Start, Safe, Drive Direct 0;
2. the other OI bauds: at each, Start and Baud back to the model's rate, then step 1 at that rate.

If none is confirmed the caller must say "the robot may still be moving" (exit 3), with ``tried``.
Uses only the public methods of ``Create`` (stop, start_stream, read_frame, stop_stream, send_raw,
set_host_baud, clock).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from create_vc.driver.errors import ConnectionLost, StreamStalled
from create_vc.errors import CreateVcError
from firmware_protocol import commands
from firmware_protocol.models import BAUD_CODES, DEFAULT_BAUD

#: Packets that show what the robot obeys: requested velocity, radius, right and left wheel (OI 39-42).
OBEYED_IDS = (39, 40, 41, 42)
#: The stream a confirmation reads when none runs (or the running one lacks 39-42): mode plus 39-42, and
#: 19/20, so that a Create 1 stream is not "sparse" (its start would first query 19/20, a reply a
#: damaged link may not give; the counters are no longer needed once stopping). 17 bytes a frame.
CONFIRM_STREAM_IDS = (35, 39, 40, 41, 42, 19, 20)
#: Frames to wait for the stop to show (the command in flight and the robot's 15 ms cycle: 2 suffice on
#: a good link; a USB adapter's batching may hold a few more).
CONFIRM_FRAMES = 8
#: Zero bytes sent to complete a command the firmware may be waiting on, escalating: none, a Song's 34
#: data bytes (16 notes), a Query List's 255 ids plus its count.
FILL_BYTES = (0, 34, 256)
#: After Baud (129) the robot ignores host bytes for 100 ms (C2 spec); wait a little longer.
BAUD_SETTLE_S = 0.15

Note = Callable[[str, Mapping[str, Any]], None]


@dataclass(frozen=True)
class StopCheck:
    """Whether the stop was seen obeyed in a checksummed frame, how, and everything tried on the way."""

    confirmed: bool
    tried: tuple[str, ...]
    confirmed_at_s: float | None = None

    def describe(self) -> str:
        """What was tried, in a few words for the one-line message (the full list is in ``tried``)."""
        if not self.tried:
            return "nothing could be sent"
        recoveries = [step for step in self.tried if "fill bytes" in step]
        rates = {step.split(" baud")[0].split()[-1] for step in recoveries if " baud" in step}
        bauds = sorted(rates, key=int)
        text = self.tried[0]
        if recoveries:
            text += f", then {len(recoveries)} link recoveries (fill bytes, Start, Safe, Drive Direct 0"
            text += f"; at {', '.join(bauds)} baud)" if bauds else ")"
        failures = [step for step in self.tried if "failed" in step or step.startswith("lost")]
        if failures:
            text += f"; last failure: {failures[-1]}"
        return text


def obeys_stop(values: Mapping[int, int]) -> bool:
    """True if a frame's requested wheel speeds (41/42, and 39 if present) are all 0."""
    if 41 not in values or 42 not in values:
        return False
    return all(values.get(pid, 0) == 0 for pid in (39, 41, 42))


def confirm_stop(create: Any, frames: int = CONFIRM_FRAMES) -> float | None:
    """Read up to ``frames`` stream frames for one that shows the stop obeyed; its time, or None.

    Starts a stream of 35 and 39-42 when the running one does not carry 39-42. Only checksummed stream
    frames count, never a Create 1 Query List reply (``queried``), which has no checksum.
    """
    if not create.streaming or not all(pid in create.stream_ids for pid in OBEYED_IDS):
        if create.streaming:
            create.stop_stream()
        create.start_stream(CONFIRM_STREAM_IDS)
    for _ in range(frames):
        try:
            frame = create.read_frame()
        except StreamStalled:
            continue
        if frame.queried:
            continue
        if obeys_stop(frame.values):
            return float(frame.time_s)
    return None


def verified_stop(create: Any, note: Note | None = None) -> StopCheck:
    """Stop the wheels and confirm it; recover the link if needed (see the module docstring). Never raises
    for device trouble: the outcome says whether the stop is confirmed."""
    note = note or (lambda _kind, _fields: None)
    tried: list[str] = []
    if create.closed:
        return StopCheck(False, ("the port was already closed",))
    home = DEFAULT_BAUD[create.model] if create.baud not in BAUD_CODES.values() else create.baud
    try:
        create.stop()
        note("stop_command", {"command": "drive_direct 0 0", "baud": create.baud})
        tried.append("Drive Direct 0")
        at = confirm_stop(create)
        if at is not None:
            return _confirmed(tried, at, note)
    except ConnectionLost as error:
        tried.append(f"Drive Direct 0 failed: {error}")
        return _unconfirmed(tried, note)
    except (CreateVcError, RuntimeError, ValueError) as error:
        tried.append(f"Drive Direct 0 failed: {error}")
    for fill in FILL_BYTES:
        outcome = _attempt(create, home, fill, None, tried, note)
        if outcome is not None:
            return outcome
        if tried and tried[-1].startswith("lost"):
            return _unconfirmed(tried, note)
    for baud in BAUD_CODES.values():
        if baud == home:
            continue
        outcome = _attempt(create, home, FILL_BYTES[-1], baud, tried, note)
        if outcome is not None:
            return outcome
        if tried and tried[-1].startswith("lost"):
            return _unconfirmed(tried, note)
    try:
        create.set_host_baud(home)
    except CreateVcError:
        pass
    return _unconfirmed(tried, note)


def _attempt(
    create: Any, home: int, fill: int, other_baud: int | None, tried: list[str], note: Note
) -> StopCheck | None:
    """One recovery step; a StopCheck if confirmed, None otherwise (a lost port is noted in ``tried``)."""
    what = f"{fill} fill bytes, Start, Safe, Drive Direct 0"
    if other_baud is not None:
        what = f"from {other_baud} baud: Start, Baud {home}, then {what}"
    try:
        if create.streaming:
            create.stop_stream()
        if other_baud is not None:
            create.set_host_baud(other_baud)
            # The robot took a Baud command, so it is between commands: a short fill is enough here.
            short = max(8, min(fill, other_baud // 100))
            create.send_raw(bytes(short) + commands.start() + commands.baud(home))
            create.clock.sleep(BAUD_SETTLE_S + (short + 3) * 10.0 / other_baud)
            create.set_host_baud(home)
        create.send_raw(
            bytes(fill) + commands.start() + commands.safe() + commands.drive_direct(0, 0), flush_input=True
        )
        create.clock.sleep(0.03 + fill * 10.0 / home)
        note("stop_command", {"command": what, "baud": create.baud})
        tried.append(f"{what} at {create.baud} baud")
        at = confirm_stop(create)
        if at is not None:
            return _confirmed(tried, at, note)
    except ConnectionLost as error:
        tried.append(f"lost the port during recovery: {error}")
    except (CreateVcError, RuntimeError, ValueError) as error:
        tried.append(f"{what} failed: {' '.join(str(error).split())}")
    return None


def _confirmed(tried: list[str], at: float, note: Note) -> StopCheck:
    note("stop_confirmed", {"t": at, "tried": list(tried)})
    return StopCheck(True, tuple(tried), at)


def _unconfirmed(tried: list[str], note: Note) -> StopCheck:
    note("stop_unconfirmed", {"tried": list(tried)})
    return StopCheck(False, tuple(tried))


__all__ = ["StopCheck", "confirm_stop", "obeys_stop", "verified_stop"]
