"""create-vc: vc-method planning and a safe executive for the iRobot Create."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("create-vc")
except PackageNotFoundError:  # running from a source tree without an install
    __version__ = "0.0.0+unknown"

import serial as _serial

# Make `serial.serial_for_url("createsim://...")` find the simulated robot's URL handler
# (module create_vc.sim.protocol_createsim), the way pyserial finds its own loop:// and spy://.
if "create_vc.sim" not in _serial.protocol_handler_packages:
    _serial.protocol_handler_packages.append("create_vc.sim")
