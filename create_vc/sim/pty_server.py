"""Serve a Simulator on a pseudo-terminal in real time, like a Create behind a USB serial adapter.

The slave side is raw (no echo, no newline translation, no signals), and the server keeps its own
slave descriptor open, so the master never sees EOF/EIO when a client closes: clients may open and
close the device again and again, and the robot keeps running between them. Bytes the robot sends
while nobody reads fill the pty buffer and are then lost (a client's open flushes what is left;
pyserial does). Host bytes reach the firmware at the pace of the robot's baud. A pty moves bytes at
any speed, but it keeps the rate the client set (termios, shared by every descriptor of the slave), so
the server reads it and a client at the wrong rate hears nothing, as on a real robot and createsim://.
A pty has no modem lines: RTS/DTR (BRC) cannot be simulated here.
"""

from __future__ import annotations

import errno
import os
import pty
import select
import termios
import tty
from collections.abc import Callable

from create_vc.sim.simulator import Simulator
from firmware_protocol.models import BAUD_CODES

#: Longest time the loop sleeps, so a stop request is seen promptly.
_MAX_WAIT_S = 0.05
#: Shortest sleep between output deliveries (bytes come out in ~1 ms bursts).
_MIN_WAIT_S = 0.001
#: termios speed constant -> bits per second, for the rates the OI knows.
_SPEEDS = {
    getattr(termios, f"B{rate}"): rate
    for rate in BAUD_CODES.values()
    if hasattr(termios, f"B{rate}")
}


class PtyServer:
    """Owns one pty pair and moves bytes between it and the Simulator on the realtime clock."""

    def __init__(self, sim: Simulator, link_path: str | None = None) -> None:
        if sim.clock.kind != "realtime":
            raise ValueError("the pty server needs a Simulator on the realtime clock")
        self.sim = sim
        self._master, self._slave = pty.openpty()
        tty.setraw(self._slave)
        attrs = termios.tcgetattr(self._slave)
        attrs[3] &= ~(termios.ECHO | termios.ECHONL | termios.ICANON | termios.ISIG | termios.IEXTEN)
        attrs[1] &= ~termios.OPOST
        termios.tcsetattr(self._slave, termios.TCSANOW, attrs)
        os.set_blocking(self._master, False)
        self.device_path = os.ttyname(self._slave)
        self.link_path = link_path
        if link_path:
            if os.path.islink(link_path):
                os.unlink(link_path)
            os.symlink(self.device_path, link_path)
        self.path = link_path or self.device_path
        self.bytes_from_host = 0
        self.bytes_to_host = 0
        self.bytes_lost = 0

    def serve(self, should_stop: Callable[[], bool]) -> None:
        """Run until ``should_stop()`` is true or the simulated cable is pulled."""
        sim = self.sim
        clock = sim.clock
        master = self._master
        while not should_stop():
            now = clock.now()
            sim.run_until(now)
            sim.host_baud = self.client_baud()
            if sim.disconnected:
                break
            out = sim.take_output()
            if out:
                self._write(out)
            due = sim.output_due_s(1)
            wake = sim.next_event_s() if due is None else min(due, sim.next_event_s())
            wait = min(max(wake - clock.now(), _MIN_WAIT_S), _MAX_WAIT_S)
            try:
                ready, _, _ = select.select([master], [], [], wait)
            except InterruptedError:
                continue
            if ready:
                try:
                    data = os.read(master, 4096)
                except BlockingIOError:
                    continue
                except OSError as error:
                    if error.errno == errno.EIO:  # no client side open (should not happen: we hold one)
                        continue
                    raise
                if data:
                    self.bytes_from_host += len(data)
                    sim.run_until(clock.now())
                    sim.host_baud = self.client_baud()  # the client may have just opened and set it
                    sim.receive(data, sim.time_s)

    def client_baud(self) -> int | None:
        """The rate the client set on the pty (-1: none the OI and termios share; None: unreadable)."""
        try:
            speed = termios.tcgetattr(self._slave)[5]
        except termios.error:
            return None
        return _SPEEDS.get(speed, -1)

    def _write(self, data: bytes) -> None:
        try:
            written = os.write(self._master, data)
        except BlockingIOError:
            written = 0
        except OSError as error:
            if error.errno != errno.EIO:
                raise
            written = 0
        self.bytes_to_host += written
        self.bytes_lost += len(data) - written

    def close(self) -> None:
        """Close both ends and remove the symlink."""
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        if self.link_path and os.path.islink(self.link_path):
            os.unlink(self.link_path)

    def summary(self) -> str:
        """One line: what the robot saw and where it ended up."""
        import math

        s = self.sim.stats
        t = self.sim.truth
        return (
            f"sim: {self.sim.model.value} bytes_in={self.bytes_from_host} bytes_out={self.bytes_to_host} "
            f"commands={s.commands} frames={s.frames} replies={s.replies} "
            f"unknown_opcodes={s.unknown_opcodes} "
            f"reflexes={s.reflexes} sim_time={self.sim.time_s:.3f}s "
            f"pose=({t.x_m:.3f} m, {t.y_m:.3f} m, {math.degrees(t.heading_rad):.1f} deg) mode={t.mode}"
        )
