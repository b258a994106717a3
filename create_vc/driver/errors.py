"""The driver's errors: every one is a DeviceError (exit code 3) with a one-line message naming the port."""

from __future__ import annotations

from create_vc.errors import DeviceError


class NoAnswer(DeviceError):
    """The connect handshake got no valid OI mode reply (packet 35) from the robot."""


class ModeError(DeviceError):
    """The robot reports a different OI mode than the one just commanded."""


class StreamStalled(DeviceError):
    """No valid stream frame arrived within 3 stream periods (45 ms of the port's clock)."""


class ConnectionLost(DeviceError):
    """The serial port failed or disconnected while in use."""


def no_answer_message(port: str, model: str, baud: int) -> str:
    """The handshake failure text: the port, the settings tried, and the usual causes in one line."""
    return (
        f"no answer from the robot on {port} ({model} at {baud} baud); likely causes: the wrong model or "
        f"baud (--model/--baud), a robot left at 19200 baud by a button or BRC reset (power-cycle it), "
        f"a sleeping robot (press Power/Clean to wake it), or the cable (TX/RX, a USB adapter without a "
        f"level shifter, or the wrong connector)"
    )
