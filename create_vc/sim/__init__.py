"""The simulated iRobot Create 1 / Create 2: OI firmware, physics, faults, a createsim:// port and a pty.

Public API: ``Simulator`` (with ``truth``, ``trace``, ``schedule``, ``add_obstacle``, ``stats``),
``SimConfig`` (every switch; ``SimConfig.from_query`` parses createsim:// URLs), ``Truth``, the fault
events (``Cliff``, ``WheelDrop``, ``StopStream``, ``Disconnect``, ``TextLine``) and the clocks.
"""

from create_vc.sim.clock import LockstepClock, RealtimeClock
from create_vc.sim.config import SimConfig
from create_vc.sim.faults import Cliff, Disconnect, StopStream, TextLine, WheelDrop
from create_vc.sim.simulator import Simulator, Truth, build_simulator

__all__ = [
    "Cliff",
    "Disconnect",
    "LockstepClock",
    "RealtimeClock",
    "SimConfig",
    "Simulator",
    "StopStream",
    "TextLine",
    "Truth",
    "WheelDrop",
    "build_simulator",
]
