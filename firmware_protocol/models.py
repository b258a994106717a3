"""Robot models, OI modes, baud codes and each model's physical constants (docs/oi_notes.md §1, §5, §6)."""

from __future__ import annotations

from enum import Enum, IntEnum
from typing import TYPE_CHECKING


class Model(str, Enum):
    """The two robots this codec speaks to: Create 1 (OI v2, 2006) and Create 2 (Roomba 600 OI)."""

    CREATE1 = "create1"
    CREATE2 = "create2"


class Mode(IntEnum):
    """OI modes as reported by sensor packet 35."""

    OFF = 0
    PASSIVE = 1
    SAFE = 2
    FULL = 3


#: The rate each model's OI listens at after power-up.
DEFAULT_BAUD: dict[Model, int] = {Model.CREATE1: 57600, Model.CREATE2: 115200}

#: Baud command (129) data byte -> bits per second; the same codes on both models.
BAUD_CODES: dict[int, int] = {
    0: 300,
    1: 600,
    2: 1200,
    3: 2400,
    4: 4800,
    5: 9600,
    6: 14400,
    7: 19200,
    8: 28800,
    9: 38400,
    10: 57600,
    11: 115200,
}

_CODE_FOR_BPS = {bps: code for code, bps in BAUD_CODES.items()}


def baud_code(bps: int) -> int:
    """The Baud command's data byte for a rate in bits per second; ValueError if the OI has no such rate."""
    try:
        return _CODE_FOR_BPS[bps]
    except (KeyError, TypeError):
        rates = ", ".join(str(rate) for rate in BAUD_CODES.values())
        raise ValueError(f"baud {bps!r} is not an OI rate; use one of {rates}") from None


def as_model(model: Model | str) -> Model:
    """Accept a Model or its string value ("create1", "create2"); ValueError otherwise."""
    if isinstance(model, Model):
        return model
    try:
        return Model(model)
    except ValueError:
        raise ValueError(f"model {model!r} is not one of create1, create2") from None


def geometry(model: Model | str) -> RobotSpec:
    """The RobotSpec of a model (kept for callers of the older name; see firmware_protocol.robot_spec)."""
    from firmware_protocol.robot_spec import robot_spec

    return robot_spec(model)


if TYPE_CHECKING:
    from firmware_protocol.robot_spec import RobotSpec
