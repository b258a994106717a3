"""The script compiler's choices (``ScriptOptions``) and the Create 1's script capacity."""

from __future__ import annotations

from dataclasses import dataclass, field

from create_vc.script.firmware import FirmwareModel
from firmware_protocol import commands

#: Bytes a Create 1 script can hold (docs/oi_notes.md, Script opcode 152).
SCRIPT_CAPACITY_BYTES = commands.MAX_SCRIPT_BYTES


@dataclass(frozen=True)
class ScriptOptions:
    """Choices of the compiler; the defaults suit a real Create 1."""

    firmware: FirmwareModel = field(default_factory=FirmwareModel)
    #: Each wheel's speed in a turn in place (m/s): slow keeps the stop overshoot small and predictable.
    spin_wheel_speed_mps: float = 0.05
    #: Wait this long (s, 0..25.5) after Play before moving, e.g. to unplug the cable and step back.
    start_delay_s: float = 0.0
    #: Start moving only when the robot's Play button is pressed (Wait Event 17).
    wait_for_play_button: bool = False
    capacity_bytes: int = SCRIPT_CAPACITY_BYTES
    #: Clearance (m) kept in reserve for the open-loop robot straying from the path: the steps obey
    #: the braking constraint with this much less clearance (at most half the clearance at any point).
    path_allowance_m: float = 0.03
    #: Spacing of the grid the speed steps are placed on (m).
    grid_step_m: float = 0.005
