"""Store a compiled script in a Create 1, read it back to verify it, and optionally play it.

The handshake (Start, mode check, pausing a stale stream) is the driver's (``create_vc.driver.Create``);
the script commands go out on the same port. The driver exposes no raw-bytes API, so this module hands
it a thin port wrapper (``_SharedPort``) and writes the script bytes through that wrapper itself.

After Play Script (153) the wrapper is *detached*: the driver's closing sequence (Drive Direct 0, Pause
Stream, Start → Passive) would stop the script the user asked to run, so those bytes are dropped and
the robot is left playing. Without --play the driver closes normally (wheels stopped, Passive).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from create_vc.errors import DeviceError
from firmware_protocol import commands

#: Time (s) the robot gets to answer Show Script (its reply is at most 101 bytes: 18 ms at 57600 baud).
SHOW_TIMEOUT_S = 0.5


class _SharedPort:
    """A pyserial port shared with the driver: writes can be cut off, and closing is left to the owner."""

    def __init__(self, port: Any) -> None:
        object.__setattr__(self, "_port", port)
        object.__setattr__(self, "_detached", False)

    def detach(self) -> None:
        """Drop every later write (the robot keeps playing its script when the driver closes)."""
        object.__setattr__(self, "_detached", True)

    def write(self, data: bytes) -> int:
        if self._detached:
            return len(data)
        return int(self._port.write(data))

    def close(self) -> None:
        """The port's owner closes it; the driver only lets go of it."""

    def __getattr__(self, name: str) -> Any:
        return getattr(self._port, name)

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._port, name, value)


@dataclass(frozen=True)
class UploadResult:
    """What happened on the robot: the bytes read back by Show Script, and whether Play was sent."""

    stored: bytes
    played: bool


def _read_reply(port: Any, clock: Any, size: int, timeout_s: float) -> bytes:
    """Up to ``size`` bytes within ``timeout_s`` of the clock's time."""
    deadline = clock.now() + timeout_s
    data = b""
    while len(data) < size:
        remaining = deadline - clock.now()
        if remaining <= 0.0:
            break
        port.timeout = remaining
        chunk = bytes(port.read(size - len(data)))
        if not chunk and clock.now() >= deadline:
            break
        data += chunk
    return data


def show_script(port: Any, clock: Any, timeout_s: float = SHOW_TIMEOUT_S) -> bytes:
    """Send Show Script (154) and return the stored script's bytes (it halts a running stream)."""
    port.reset_input_buffer()
    port.write(commands.show_script())
    port.flush()
    head = _read_reply(port, clock, 1, timeout_s)
    if not head:
        raise DeviceError(f"{_name(port)}: no reply to Show Script (154): is this a Create 1?")
    body = _read_reply(port, clock, head[0], timeout_s)
    if len(body) != head[0]:
        raise DeviceError(
            f"{_name(port)}: Show Script (154) announced {head[0]} bytes but {len(body)} arrived; try again"
        )
    return body


def _name(port: Any) -> str:
    return str(getattr(port, "name", None) or getattr(port, "port", None) or "the robot")


def upload_script(port: Any, body: bytes, *, play: bool = False, clock: Any = None) -> UploadResult:
    """Connect over ``port`` (an open pyserial port the caller owns), store ``body``, verify, maybe play.

    Raises DeviceError (exit 3) if the robot does not answer or the read-back differs from ``body``.
    The port stays open for the caller (a test may keep watching the simulator through it).
    """
    from create_vc.driver import Create

    shared = _SharedPort(port)
    robot = Create(shared, model="create1", clock=clock)  # type: ignore[arg-type]
    try:
        robot.connect()
        shared.write(commands.script(body))
        shared.flush()
        stored = show_script(shared, robot.clock)
        if stored != body:
            same = (i for i, (a, b) in enumerate(zip(stored, body, strict=False)) if a != b)
            first = next(same, min(len(stored), len(body)))
            raise DeviceError(
                f"{robot.port_name}: the script read back differs from the one sent at byte {first} "
                f"({len(stored)} bytes stored, {len(body)} sent); check the cable and baud, then upload again"
            )
        if play:
            shared.write(commands.play_script())
            shared.flush()
            shared.detach()
        return UploadResult(stored=stored, played=play)
    finally:
        robot.close()


@dataclass(frozen=True)
class SimOutcome:
    """Where a simulated Create 1 really ended after playing a script (ground truth, not odometry)."""

    x_m: float
    y_m: float
    heading_rad: float
    duration_s: float  # from Play to the last tick with a wheel moving
    touched: bool  # the disc touched a wall or obstacle on the way


def simulated_outcome(port: Any, compiled: Any, slack_s: float = 2.0) -> SimOutcome:
    """Let a simulated port run the playing script (sleeping on its clock, no host bytes), then read truth.

    ``port`` is a createsim:// port on which ``upload_script(..., play=True)`` has just returned.
    """
    sim = port.sim
    started = sim.truth.time_s
    port.clock.sleep(compiled.predicted.duration_s + slack_s)
    trace = [row for row in sim.trace if row.time_s >= started]
    moving = [row for row in trace if row.left_mps != 0.0 or row.right_mps != 0.0]
    end = sim.truth
    last_moving = moving[-1].time_s if moving else started
    return SimOutcome(
        x_m=end.x_m,
        y_m=end.y_m,
        heading_rad=end.heading_rad,
        duration_s=last_moving - started,
        touched=any(row.in_contact for row in trace),
    )
