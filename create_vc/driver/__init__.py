"""The Open Interface driver: a `Create` over a serial port (or the simulator), in SI units.

with Create("/dev/ttyUSB0", model="create2") as robot:
    robot.safe()
    robot.start_stream()
    robot.drive(0.2, math.inf)
    frame = robot.read_frame()   # SensorFrame; robot.pose follows the odometry
"""

from create_vc.driver.clock import Clock, MonotonicClock
from create_vc.driver.create import (
    ALL_SENSORS_GROUP,
    DEFAULT_STREAM_IDS,
    STALL_PERIODS,
    STREAM_PERIOD_S,
    Create,
    stream_budget_bytes,
)
from create_vc.driver.errors import ConnectionLost, ModeError, NoAnswer, StreamStalled
from create_vc.driver.frames import SensorFrame, StreamStats
from create_vc.driver.modes import ModeReader
from create_vc.driver.motion import (
    MAX_RADIUS_M,
    MAX_SPEED_MPS,
    DriveCommand,
    drive_command,
    drive_direct_command,
    spin_command,
)
from create_vc.driver.odometry import Odometry, Pose2D, Velocity, reconcile_truncated
from firmware_protocol.models import Mode, Model

__all__ = [
    "ALL_SENSORS_GROUP",
    "DEFAULT_STREAM_IDS",
    "MAX_RADIUS_M",
    "MAX_SPEED_MPS",
    "STALL_PERIODS",
    "STREAM_PERIOD_S",
    "Clock",
    "ConnectionLost",
    "Create",
    "DriveCommand",
    "Mode",
    "ModeError",
    "ModeReader",
    "Model",
    "MonotonicClock",
    "NoAnswer",
    "Odometry",
    "Pose2D",
    "SensorFrame",
    "StreamStalled",
    "StreamStats",
    "Velocity",
    "drive_command",
    "drive_direct_command",
    "reconcile_truncated",
    "spin_command",
    "stream_budget_bytes",
]
