"""The simulated link: BRC edges, the 19200 pulses, sleep, reflexes during a wait, the pty's baud."""

from __future__ import annotations

import threading

import pytest
import serial

from create_vc.sim import RealtimeClock, SimConfig, Simulator
from create_vc.sim.brc import BrcPin
from create_vc.sim.pty_server import PtyServer
from firmware_protocol import commands
from tests.support.sim import open_sim, read_for


def test_brc_counts_only_three_low_pulses_of_50_to_500_ms() -> None:
    switched: list[float] = []
    pin = BrcPin(lambda now: None, switched.append)
    t = 0.0
    for width in (0.6, 0.2, 0.2):  # the first is too long: it does not count
        pin.set(True, t)
        pin.set(False, t + width)
        t += width + 0.3
    assert switched == []
    pin.set(True, t)
    pin.set(False, t + 0.1)
    assert switched == [pytest.approx(t + 0.1)]


def test_rts_drives_brc_and_dtr_does_not_by_default() -> None:
    port = open_sim("create2", sleep=1)
    port.clock.sleep(2.0)
    assert port.sim.firmware.asleep
    port.dtr = False
    port.dtr = True
    assert port.sim.firmware.asleep
    port.rts = False
    port.rts = True  # asserted again: a falling edge on BRC
    assert not port.sim.firmware.asleep and port.sim.stats.wakes == 1


def test_dtr_wired_cable() -> None:
    port = open_sim("create2", sleep=1, brc="dtr")
    port.clock.sleep(2.0)
    port.rts = False
    port.rts = True
    assert port.sim.firmware.asleep
    port.dtr = False
    port.dtr = True
    assert not port.sim.firmware.asleep


def test_safe_and_full_never_sleep() -> None:
    port = open_sim("create2", sleep=1)
    port.write(commands.start() + commands.safe())
    port.clock.sleep(5.0)
    assert not port.sim.firmware.asleep and port.sim.mode == 2


@pytest.mark.parametrize(("wait_reflexes", "stopped"), [(1, True), (0, False)])
def test_a_cliff_during_a_script_wait(wait_reflexes: int, stopped: bool) -> None:
    port = open_sim("create1", cliff_at=1.0, wait_reflexes=wait_reflexes)
    body = commands.drive_direct(200, 200) + bytes([155, 50]) + commands.drive_direct(0, 0)  # 5 s wait
    port.write(commands.start() + commands.safe() + commands.script(body) + commands.play_script())
    port.clock.sleep(2.0)
    truth = port.sim.truth
    assert (truth.left_mps == 0.0) is stopped
    assert (port.sim.mode == 1) is stopped


def _serve(sim: Simulator):  # type: ignore[no-untyped-def]
    srv = PtyServer(sim)
    stop = threading.Event()
    thread = threading.Thread(target=srv.serve, args=(stop.is_set,), daemon=True)
    thread.start()
    return srv, stop, thread


def test_the_pty_server_hears_nothing_at_a_wrong_baud() -> None:
    sim = Simulator("create2", config=SimConfig(clock="realtime"), clock=RealtimeClock())
    srv, stop, thread = _serve(sim)
    try:
        with serial.Serial(srv.path, 57600, timeout=0.3) as port:
            port.write(bytes([128, 142, 35]))
            assert port.read(1) == b""
        with serial.Serial(srv.path, 115200, timeout=2.0) as port:
            port.write(bytes([128, 142, 35]))
            assert port.read(1) == b"\x01"
    finally:
        stop.set()
        thread.join(timeout=2.0)
        srv.close()


def test_receive_batching_delivers_every_byte() -> None:
    port = open_sim("create2", rx_batch=0.016)
    port.write(commands.start() + commands.stream("create2", [7, 35]))
    data = read_for(port, 3.0)
    frames = data.count(bytes([19, 4, 7]))
    assert 197 <= frames <= 200  # 3 s of 15 ms frames, the last one or two still in the adapter
    # A batch opens with a frame and closes 16 ms later, after the next frame began: two frames each.
    assert port.sim.usb is not None and 95 <= port.sim.usb.batches <= 105
