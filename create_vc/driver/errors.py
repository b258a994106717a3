"""The driver's errors: every one is a DeviceError (exit code 3) with a one-line message naming the port."""

from __future__ import annotations

from collections.abc import Sequence

from create_vc.errors import DeviceError


class NoAnswer(DeviceError):
    """The connect handshake got no valid OI mode reply (packet 35) from the robot."""


class ModeError(DeviceError):
    """The robot reports a different OI mode than the one just commanded."""


class StreamStalled(DeviceError):
    """No valid stream frame arrived within 3 stream periods (45 ms of the port's clock)."""


class ConnectionLost(DeviceError):
    """The serial port failed or disconnected while in use."""


def no_answer_message(
    port: str,
    model: str,
    baud: int,
    tried: Sequence[int] = (),
    woke: bool = False,
    wake: bool = True,
) -> str:
    """The handshake failure text: the port, the settings tried, and the usual causes in one line."""
    others = [rate for rate in tried if rate != baud]
    searched = f", nor at {', '.join(str(rate) for rate in others)} baud" if others else ""
    if woke:
        sleeping = (
            "a sleeping robot that the wake pulse (BRC on RTS/DTR) did not reach: the cable may not wire "
            "BRC, so press Power/Clean to wake it"
        )
    elif wake:
        sleeping = "a sleeping robot (this port has no RTS/DTR for a wake pulse: press Power/Clean)"
    else:
        sleeping = "a sleeping robot (--no-wake sent no wake pulse: press Power/Clean, or drop --no-wake)"
    return (
        f"no answer from the robot on {port} ({model} at {baud} baud{searched}); likely causes: the wrong "
        f"model or baud (--model/--baud; a Create left at 19200 baud by BRC pulses or a button reset stays "
        f"there until its battery is removed), {sleeping}, a robot that is off, or the cable (TX/RX, a USB "
        f"adapter without a level shifter, or the wrong connector)"
    )
