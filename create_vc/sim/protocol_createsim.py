"""pyserial URL handler ``createsim://``: a pyserial-compatible port with a simulated Create behind it.

``serial.serial_for_url("createsim://?model=create2&mission=missions/x.yaml&seed=1", baudrate=115200,
timeout=0.1)`` finds this module through ``serial.protocol_handler_packages`` (create_vc/__init__.py
registers "create_vc.sim"). The query parameters are documented in ``create_vc.sim.config``.

The port exposes ``port.sim`` (the Simulator: ``truth``, ``trace``, ``schedule``, ``stats``, ...) and
``port.clock`` (``now()``, ``sleep(s)``), so a driver can run on simulated time.

- Lockstep clock (default): simulated time moves only while the client waits. ``read(n)`` advances it
  until n bytes have arrived or ``timeout`` seconds of simulated time have passed, whichever is first;
  ``timeout=0`` returns what has arrived without advancing; ``timeout=None`` would block forever on
  a silent robot, so it is capped at ``timeout_cap`` (default 10 s) of simulated time. ``write`` takes
  no simulated time (the bytes then travel at the robot's baud); ``clock.sleep(s)`` advances time.
- Realtime clock: the robot follows the wall clock; reads sleep for real.
- The port's ``baudrate`` must match the robot's (57600 on create1, 115200 on create2 at power-on,
  or what a Baud command set): otherwise the robot ignores the host and the host receives nothing,
  which is what a wrong-baud client of a real robot sees. pyserial's default of 9600 is wrong for both.
- Closing and reopening the port keeps the same robot (it stays powered, like a USB adapter
  unplugged from the host side only). Bytes it sends while the port is closed are lost.
- After ``disconnect_at`` every read and write raises ``serial.SerialException``.
- Received bytes beyond 4095 not yet read are lost, like the Linux tty buffer.
- RTS and DTR reach the robot's BRC pin (``brc=rts`` by default; create_vc.sim.brc): asserted is BRC
  low. Opening the port asserts both (pyserial's default), closing drops them (Linux HUPCL).
- ``set_low_latency_mode(True)`` cuts the ``rx_batch`` receive batching to 1 ms (``low_latency=refuse``:
  it fails, like an OS without it); ``latency_timer_ms`` reads the current batching.
"""

from __future__ import annotations

import numbers
from urllib.parse import urlsplit

from serial.serialutil import PortNotOpenError, SerialBase, SerialException, to_bytes

from create_vc.errors import CreateVcError
from create_vc.sim.clock import LockstepClock, RealtimeClock
from create_vc.sim.config import SimConfig
from create_vc.sim.simulator import HOST_BUFFER_BYTES, Simulator, build_simulator
from firmware_protocol.models import BAUD_CODES


class Serial(SerialBase):
    """A serial port whose other end is a simulated iRobot Create."""

    #: The rates the OI's Baud command knows (the same codes on both models).
    BAUDRATES = tuple(BAUD_CODES.values())

    def __init__(self, *args, **kwargs) -> None:  # type: ignore[no-untyped-def]
        self.sim: Simulator | None = None
        self.clock: LockstepClock | RealtimeClock | None = None
        self._url: str | None = None
        self._rx = bytearray()
        self.overrun_bytes = 0
        super().__init__(*args, **kwargs)

    # -- pyserial plumbing ----------------------------------------------------------------------

    def open(self) -> None:
        """Build (or reconnect to) the simulated robot the URL describes."""
        if self.is_open:  # type: ignore[has-type]
            raise SerialException("createsim: port is already open")
        if self._port is None:
            raise SerialException("createsim: port must be configured before it can be used")
        self.from_url(self._port)
        self._reconfigure_port()
        self.is_open = True
        self.reset_input_buffer()
        self._update_rts_state()
        self._update_dtr_state()

    def from_url(self, url: str) -> None:
        """Parse the URL and make the Simulator (only once per URL, so a reopen finds the same robot)."""
        if self.sim is not None and self._url == url:
            return
        parts = urlsplit(url)
        if parts.scheme != "createsim":
            raise SerialException(f"createsim: expected a URL like createsim://?model=create2, got {url!r}")
        if parts.netloc or parts.path not in ("", "/"):
            raise SerialException(
                f"createsim: put every setting in the query, e.g. createsim://?model=create2; got {url!r}"
            )
        try:
            config = SimConfig.from_query(parts.query)
        except ValueError as error:
            raise SerialException(str(error)) from None
        try:
            self.sim = build_simulator(config)
        except (OSError, ValueError, CreateVcError) as error:  # e.g. the mission loader's InputError
            raise SerialException(f"createsim: {error}") from None
        self.clock = self.sim.clock
        self._url = url

    def _reconfigure_port(self) -> None:
        if not isinstance(self._baudrate, numbers.Integral) or not 0 < int(self._baudrate) < 2**32:
            raise ValueError(f"invalid baudrate: {self._baudrate!r}")
        if self.sim is not None:
            self.sim.host_baud = int(self._baudrate)

    def close(self) -> None:
        """Close the host side; the robot keeps running (on the lockstep clock it simply waits)."""
        if self.is_open and self.sim is not None and not self.sim.disconnected:
            self._catch_up()
            self.sim.take_output()
            self.sim.set_host_line("rts", False)
            self.sim.set_host_line("dtr", False)
        self._rx.clear()
        self.is_open = False

    def _update_rts_state(self) -> None:
        if self.is_open and self.sim is not None:
            self._catch_up()
            self.sim.set_host_line("rts", bool(self._rts_state))

    def _update_dtr_state(self) -> None:
        if self.is_open and self.sim is not None:
            self._catch_up()
            self.sim.set_host_line("dtr", bool(self._dtr_state))

    def set_low_latency_mode(self, low_latency_settings: bool) -> None:
        """Like pyserial's Linux call: the adapter's receive timer goes to 1 ms (or back)."""
        sim = self._check()
        if sim.config.low_latency == "refuse":
            raise OSError(25, "createsim: low-latency mode not supported (low_latency=refuse)")
        sim.set_low_latency(bool(low_latency_settings))

    @property
    def latency_timer_ms(self) -> int:
        """The receive batching in ms, as /sys/bus/usb-serial/devices/<tty>/latency_timer shows it."""
        sim = self._check()
        return round(sim.usb.batch_s * 1000.0) if sim.usb is not None else 0

    def _update_break_state(self) -> None:
        pass

    @property
    def cts(self) -> bool:
        return True

    @property
    def dsr(self) -> bool:
        return True

    @property
    def ri(self) -> bool:
        return False

    @property
    def cd(self) -> bool:
        return True

    # -- I/O ------------------------------------------------------------------------------------

    def _check(self) -> Simulator:
        if not self.is_open or self.sim is None:
            raise PortNotOpenError()
        if self.sim.disconnected:
            raise SerialException(
                f"createsim: device disconnected at {self.sim.time_s:.3f} s (disconnect_at fault)"
            )
        return self.sim

    def _catch_up(self) -> None:
        sim = self.sim
        assert sim is not None and self.clock is not None
        if self.clock.kind == "realtime":
            sim.run_until(self.clock.now())

    def _pull(self) -> None:
        sim = self.sim
        assert sim is not None
        data = sim.take_output()
        if data:
            room = HOST_BUFFER_BYTES - len(self._rx)
            if len(data) > room:
                self.overrun_bytes += len(data) - max(room, 0)
                data = data[: max(room, 0)]
            self._rx += data

    @property
    def in_waiting(self) -> int:
        """Bytes that have arrived and not been read (no time passes)."""
        self._check()
        self._catch_up()
        self._pull()
        return len(self._rx)

    @property
    def out_waiting(self) -> int:
        self._check()
        return 0

    def read(self, size: int = 1) -> bytes:
        """Up to ``size`` bytes; waits (in the port's clock) until they arrive or the timeout passes."""
        sim = self._check()
        clock = self.clock
        assert clock is not None
        self._catch_up()
        rx = self._rx
        out = bytearray(rx[:size])
        del rx[:size]
        self._pull_into(out, size)
        if len(out) >= size or self._timeout == 0:
            return bytes(out)
        timeout = self._timeout if self._timeout is not None else sim.config.timeout_cap_s
        deadline = clock.now() + timeout
        if clock.kind == "lockstep":
            advance = clock.advance_to  # type: ignore[union-attr]
            while True:
                now = clock.now()
                if now >= deadline:
                    break
                due = sim.output_due_s(size - len(out))
                if due is None:
                    # Not enough on the line yet: run to the next tick (or host byte), which may send more.
                    target = sim.next_event_s()
                    advance(deadline if target > deadline else (target if target > now else now + 1e-9))
                    if sim.disconnected:
                        self._check()
                    continue
                advance(deadline if due > deadline else (due if due > now else now + 1e-9))
                if sim.disconnected:
                    self._check()
                self._pull_into(out, size)
                if len(out) >= size:
                    return bytes(out)
            self._pull_into(out, size)
            return bytes(out)
        while len(out) < size:
            now = clock.now()
            if now >= deadline:
                break
            due = sim.output_due_s(size - len(out))
            target = due if due is not None else sim.next_event_s()
            clock.sleep(min(max(min(target, deadline) - now, 0.0), 0.05))
            sim.run_until(clock.now())
            if sim.disconnected:
                self._check()
            self._pull_into(out, size)
        return bytes(out)

    def _pull_into(self, out: bytearray, size: int) -> None:
        """Bytes that arrived go straight to a waiting read; only the surplus fills the host buffer."""
        sim = self.sim
        assert sim is not None
        data = sim.take_output()
        if data:
            need = size - len(out)
            if need > 0:
                out += data[:need]
                data = data[need:]
            if data:
                room = HOST_BUFFER_BYTES - len(self._rx)
                if len(data) > room:
                    self.overrun_bytes += len(data) - max(room, 0)
                    data = data[: max(room, 0)]
                self._rx += data

    def write(self, data) -> int:  # type: ignore[no-untyped-def]
        """Send bytes to the robot; they arrive one byte time apart at the robot's baud."""
        sim = self._check()
        data = to_bytes(data)
        self._catch_up()
        sim.receive(data)
        return len(data)

    def flush(self) -> None:
        """Nothing is buffered on the host side."""
        self._check()

    def reset_input_buffer(self) -> None:
        """Discard every byte that has arrived and not been read."""
        self._check()
        self._catch_up()
        self._pull()
        self._rx.clear()

    def reset_output_buffer(self) -> None:
        """Nothing is buffered on the host side."""
        self._check()

    def cancel_read(self) -> None:
        pass

    def cancel_write(self) -> None:
        pass
