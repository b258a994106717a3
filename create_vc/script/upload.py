"""Store a compiled script in a Create 1, read it back to verify it, and optionally play it.

The driver (``create_vc.driver.Create``) owns the port: it does the handshake (Start, mode check,
pausing a stale stream), and its raw-bytes API carries the script commands (``send_raw``,
``read_exact``). After Play Script (153) the driver is *detached*, so closing it closes the port
without the usual Drive Direct 0 / Pause Stream / Start, which would stop the script the user asked to
run. Without --play the driver closes normally (wheels stopped, Passive).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from create_vc.errors import DeviceError
from firmware_protocol import commands

#: Time (s) the robot gets to answer Show Script (its reply is at most 101 bytes: 18 ms at 57600 baud).
SHOW_TIMEOUT_S = 0.5


@dataclass(frozen=True)
class UploadResult:
    """What happened on the robot: the bytes read back by Show Script, and whether Play was sent."""

    stored: bytes
    played: bool


def show_script(robot: Any, timeout_s: float = SHOW_TIMEOUT_S) -> bytes:
    """Send Show Script (154) through a connected ``Create`` and return the stored script's bytes.

    The reply is [len][bytes...]; it halts a running stream, so the driver must not be streaming.
    """
    robot.send_raw(commands.show_script(), flush_input=True)
    head = robot.read_exact(1, timeout_s)
    if not head:
        raise DeviceError(f"{robot.port_name}: no reply to Show Script (154): is this a Create 1?")
    body = robot.read_exact(head[0], timeout_s) if head[0] else b""
    if len(body) != head[0]:
        raise DeviceError(
            f"{robot.port_name}: Show Script (154) announced {head[0]} bytes but {len(body)} arrived; "
            "try again"
        )
    return bytes(body)


def upload_script(
    port: Any, body: bytes, *, play: bool = False, clock: Any = None, **link_options: Any
) -> UploadResult:
    """Connect over ``port`` (a device path or an open pyserial port), store ``body``, verify, maybe play.

    ``link_options`` go to the driver's ``Create`` (``baud``, ``wake``, ``warn``: create_vc.driver.link).

    Raises DeviceError (exit 3) if the robot does not answer or the read-back differs from ``body``.
    The port is closed on return, as the driver owns it; a createsim:// robot keeps running behind
    it (``port.sim`` and ``port.clock`` stay usable, see simulated_outcome).
    """
    from create_vc.driver import Create

    robot = Create(port, model="create1", clock=clock, **link_options)
    try:
        robot.connect()
        robot.send_raw(commands.script(body))
        stored = show_script(robot)
        if stored != body:
            same = (i for i, (a, b) in enumerate(zip(stored, body, strict=False)) if a != b)
            first = next(same, min(len(stored), len(body)))
            raise DeviceError(
                f"{robot.port_name}: the script read back differs from the one sent at byte {first} "
                f"({len(stored)} bytes stored, {len(body)} sent); check the cable and baud, then upload again"
            )
        if play:
            robot.send_raw(commands.play_script())
            robot.detach()  # closing must not stop the script just started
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
