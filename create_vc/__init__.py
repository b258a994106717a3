"""create-vc: vc-method planning and a safe executive for the iRobot Create."""

# First of all: a stop signal (Ctrl-C, SIGTERM, SIGHUP) while the program starts is recorded for the command
# instead of ending it with a traceback in the middle of an import (create_vc/startup_signals.py).
from create_vc.startup_signals import install_early as _install_early  # isort: skip

_install_early()


def __getattr__(name: str) -> str:
    """``__version__``, looked up on first use: importlib.metadata costs ~40-100 ms of every start-up
    (issue 17) and only ``--version`` reads it."""
    if name != "__version__":
        raise AttributeError(f"module 'create_vc' has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        value = version("create-vc")
    except PackageNotFoundError:  # running from a source tree without an install
        value = "0.0.0+unknown"
    globals()["__version__"] = value
    return value

import serial as _serial  # noqa: E402

# Make `serial.serial_for_url("createsim://...")` find the simulated robot's URL handler
# (module create_vc.sim.protocol_createsim), the way pyserial finds its own loop:// and spy://.
if "create_vc.sim" not in _serial.protocol_handler_packages:
    _serial.protocol_handler_packages.append("create_vc.sim")
