"""What a device command says when the robot does not answer: the likely causes, every time.

The driver's messages say what was missing (a mode reply, a Sensors reply, stream frames); this adds
why it usually is, and, on a pty served by `create-vc sim` (see create_vc.cli.sim_registry), names a
model or baud mismatch with that simulator directly.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from create_vc.errors import DeviceError

#: The usual reasons a Create stays silent (OI spec: baud and the 19200 fallback, sleep after 5 min in
#: Passive on a Create 2; users' reports: the cable and level shifting).
LIKELY_CAUSES = (
    "likely causes: the wrong model or baud (--model/--baud), a robot left at 19200 baud by a button or "
    "BRC reset (power-cycle it), a sleeping robot (press Power/Clean to wake it), or the cable"
)


def is_no_answer(error: DeviceError) -> bool:
    """True for the errors of a silent robot (no handshake reply, a short reply, a stalled stream)."""
    from create_vc.driver.errors import NoAnswer, StreamStalled

    text = str(error)
    return (
        isinstance(error, (NoAnswer, StreamStalled))
        or text.startswith("short reply")
        or "no reply to" in text
    )


def _default_baud(model: str) -> int:
    from firmware_protocol.robot_spec import robot_spec

    return robot_spec(model).default_baud


def sim_mismatch(device: str, model: str | None, baud: int | None) -> str | None:
    """The direct diagnosis when ``device`` is served by `create-vc sim` with other settings, else None."""
    from create_vc.cli.sim_registry import find_record

    record = find_record(device)
    if record is None:
        return None
    served = f"{record.model} at {record.baud} baud"
    if model is None:
        return f"{device} is `create-vc sim` serving a {served}: check that --model/--baud match it"
    wanted_baud = baud if baud is not None else _default_baud(model)
    if record.model != model:
        return (
            f"{device} is `create-vc sim` serving a {served}, not a {model}: "
            f"pass --model {record.model}"
            + (f" --baud {record.baud}" if record.baud != _default_baud(record.model) else "")
        )
    if record.baud != wanted_baud:
        return (
            f"{device} is `create-vc sim` serving a {served}, not {wanted_baud} baud: "
            f"pass --baud {record.baud}"
        )
    return None


def explain(error: DeviceError, params: Mapping[str, Any]) -> DeviceError:
    """``error`` with the likely causes (or the simulator mismatch) appended, for a silent robot only."""
    if not is_no_answer(error):
        return error
    port = params.get("port")
    model = params.get("model")
    baud = params.get("baud")
    model_text = getattr(model, "value", model)
    text = str(error)
    direct = sim_mismatch(port, model_text, baud) if isinstance(port, str) else None
    if direct is not None:
        text = f"{text}; {direct}"
    elif "likely causes" not in text:
        text = f"{text}; {LIKELY_CAUSES}"
    else:
        return error
    try:
        return type(error)(text)
    except TypeError:
        return DeviceError(text)
