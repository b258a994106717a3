"""The serial port under a `Create`: opening, byte I/O on the driver's clock, and errors that name the port.

Every failure of the port becomes a ConnectionLost (or, while opening, a DeviceError) saying which port
and what the driver was doing, so a user sees "lost the connection to the robot on /dev/ttyUSB0 while
reading" rather than a pyserial traceback. No OI knowledge lives here: only bytes, timeouts and the port.
"""

from __future__ import annotations

import termios
from collections.abc import Sequence
from typing import Any

import serial

from create_vc.driver.clock import Clock, clock_for
from create_vc.driver.errors import ConnectionLost
from create_vc.errors import DeviceError

PORT_ERRORS = (serial.SerialException, OSError)
#: Opening a file that is no terminal (``--port /dev/null``) fails in termios, whose error is no OSError.
OPEN_ERRORS = (*PORT_ERRORS, ValueError, termios.error)


class Transport:
    """One open serial port (a device path or pyserial URL to open, or an open port to adopt).

    Reads wait on ``clock`` (default: the port's own ``clock`` attribute, the simulated port's time,
    else the monotonic wall clock). The port's timeout is only changed when a read needs another one.
    """

    def __init__(
        self, port: str | serial.SerialBase, baud: int, timeout_s: float, clock: Clock | None = None
    ) -> None:
        self.baud = baud
        self.timeout_s = timeout_s
        #: True for a device path opened here (a real serial port), False for URLs and adopted ports.
        self.is_device = isinstance(port, str) and "://" not in port
        if isinstance(port, str):
            self.port_name = port
            try:
                self.port: Any = serial.serial_for_url(port, baudrate=baud, timeout=timeout_s)
            except OPEN_ERRORS as error:
                raise DeviceError(f"cannot open {port}: {open_failure(error)}") from None
        else:
            self.port = port
            self.port_name = str(getattr(port, "name", None) or getattr(port, "port", None) or port)
            try:
                port.baudrate = baud
                port.timeout = timeout_s
            except OPEN_ERRORS as error:
                raise DeviceError(f"cannot configure {self.port_name}: {open_failure(error)}") from None
        self.clock: Clock = clock if clock is not None else clock_for(self.port)
        self._read_timeout: float | None = timeout_s

    def set_baud(self, baud: int) -> None:
        """Change the host side's rate (the robot's own rate only changes by a Baud command or BRC)."""
        try:
            self.port.baudrate = baud
        except OPEN_ERRORS as error:
            raise DeviceError(f"cannot set {self.port_name} to {baud} baud: {open_failure(error)}") from None
        self.baud = baud

    def lost(self, action: str, error: BaseException) -> ConnectionLost:
        """The ConnectionLost for a port failure while ``action`` ("reading", "writing", ...)."""
        return ConnectionLost(
            f"lost the connection to the robot on {self.port_name} while {action}: {one_line(error)}"
        )

    def write(self, data: bytes) -> None:
        try:
            self.port.write(data)
        except PORT_ERRORS as error:
            raise self.lost("writing", error) from None

    def flush(self) -> None:
        """Wait until the written bytes have left (ConnectionLost "writing" on a port failure)."""
        try:
            self.port.flush()
        except PORT_ERRORS as error:
            raise self.lost("writing", error) from None

    def read(self, size: int, timeout_s: float) -> bytes:
        """Up to ``size`` bytes within one port read of at most ``timeout_s``."""
        try:
            if self._read_timeout != timeout_s:
                self.port.timeout = timeout_s
                self._read_timeout = timeout_s
            return bytes(self.port.read(size))
        except PORT_ERRORS as error:
            raise self.lost("reading", error) from None

    def read_exact(self, size: int, timeout_s: float | None = None) -> bytes:
        """Up to ``size`` bytes, waiting at most ``timeout_s`` (default the port's) of clock time in total."""
        deadline = self.clock.now() + (self.timeout_s if timeout_s is None else timeout_s)
        data = b""
        while len(data) < size:
            remaining = deadline - self.clock.now()
            if remaining <= 0:
                break
            data += self.read(size - len(data), remaining)
        return data

    def in_waiting(self) -> int:
        try:
            return int(self.port.in_waiting)
        except PORT_ERRORS as error:
            raise self.lost("reading", error) from None

    def flush_input(self) -> None:
        try:
            self.port.reset_input_buffer()
        except PORT_ERRORS as error:
            raise self.lost("flushing input", error) from None

    def close(self, goodbye: Sequence[bytes], settle_s: float) -> None:
        """Write ``goodbye`` (best effort), let the robot act for ``settle_s``, close the port; never raises.

        Each step is tried even if the one before failed: a dead port must not keep the port open, and a
        second Ctrl-C landing here still closes it.
        """
        port = self.port
        try:
            for data in goodbye:
                try:
                    port.write(data)
                except Exception:  # noqa: BLE001 - a dead port must not stop the remaining steps
                    pass
            try:
                port.flush()
                # Give the robot (or the lockstep simulator's time) a moment to act before the port goes.
                self.clock.sleep(settle_s)
            except Exception:  # noqa: BLE001
                pass
        finally:
            try:
                port.close()
            except Exception:  # noqa: BLE001
                pass


def open_failure(error: BaseException) -> str:
    """Why a port would not open, in words a user can act on."""
    errno = getattr(error, "errno", None)
    if errno is None and isinstance(error, termios.error) and error.args:
        errno = error.args[0]
    if errno is None and isinstance(error.__context__, (OSError, termios.error)):
        return open_failure(error.__context__)
    if errno == 25:
        return (
            "not a serial port (no terminal settings); give the USB serial adapter's device, "
            "e.g. /dev/ttyUSB0 (list them with: create-vc ports)"
        )
    if errno == 2:
        return (
            "no such device; check the path and that the USB cable is plugged in "
            "(list serial ports with: create-vc ports)"
        )
    if errno == 13:
        return "permission denied; join the group owning the device (often dialout) and log in again"
    if errno == 16:
        return "the device is busy; another program has it open"
    return one_line(error)


def one_line(error: BaseException) -> str:
    text = " ".join(str(error).split())
    return text or type(error).__name__
