"""The command echo check (packets 39-42 against the last command) and seeded host-byte corruption runs."""

from __future__ import annotations

import math

import pytest
import serial

from create_vc.driver import Create
from create_vc.driver.motion import STOP, drive_command, drive_direct_command
from create_vc.driver.stop import obeys_stop, verified_stop
from create_vc.errors import CreateVcError
from create_vc.executive.echo import EchoCheck
from tests.executive.test_executive_simruns import mission_paths, run_on_sim

PATHS = mission_paths()
BY_MODEL = {
    "create2": next(p for p in PATHS if "two-boxes" in str(p)),
    "create1": next(p for p in PATHS if "create1" in str(p)),
}


def _dd(left: int, right: int) -> dict[int, int]:
    return {39: 0, 40: 0, 41: right, 42: left}


def test_echo_in_flight_frame_without_the_previous_commands_packets_is_no_mismatch() -> None:
    """A Drive then a Drive Direct stop, on a stream without 39/40 (19200 baud's small set): while the stop
    is in flight the frame still shows the Drive's wheels in 41/42 and cannot be judged; past the flight
    time the same frames are a fault."""
    echo = EchoCheck(in_flight_s=0.05, persist_frames=2)
    echo.sent(drive_command(0.028, math.inf), 0.0)
    echo.sent(drive_direct_command(0.0, 0.0), 0.100)
    wheels_only = {41: 28, 42: 28}
    assert echo.check(wheels_only, 0.115) is None
    assert echo.check(wheels_only, 0.130) is None
    assert echo.check(wheels_only, 0.160) is None  # past the flight time: the first mismatch
    fault = echo.check(wheels_only, 0.175)
    assert fault is not None and "not obeying" in fault.detail


def test_echo_accepts_the_command_in_flight_then_faults_on_a_persistent_mismatch() -> None:
    echo = EchoCheck(in_flight_s=0.05, persist_frames=2)
    first = drive_direct_command(0.1, 0.1)
    echo.sent(first, 0.0)
    assert echo.check(_dd(0, 0), 0.015) is None  # the first command still on its way
    assert echo.check(_dd(100, 100), 0.030) is None
    second = drive_direct_command(0.12, 0.12)
    echo.sent(second, 0.045)
    assert echo.check(_dd(100, 100), 0.060) is None  # still the previous command: in flight
    assert echo.check(_dd(120, 120), 0.075) is None
    # The robot now obeys something never sent (a misparsed command): one frame is tolerated, two fault.
    assert echo.check(_dd(-500, -445), 0.150) is None
    fault = echo.check(_dd(-500, -445), 0.165)
    assert fault is not None and fault.code == "not_obeying"
    assert "sent Drive Direct left 120 right 120" in fault.detail
    assert "obeying Drive Direct left -500" in fault.detail


def test_echo_compares_a_drive_by_velocity_and_radius() -> None:
    echo = EchoCheck()
    straight = drive_command(0.3, math.inf)
    echo.sent(straight, 0.0)
    assert echo.check({39: 300, 40: -32768, 41: 300, 42: 300}, 0.1) is None  # 0x8000 read as signed
    assert echo.check({39: 319, 40: -32768, 41: 319, 42: 319}, 0.115) is None
    assert echo.check({39: 319, 40: -32768, 41: 319, 42: 319}, 0.130) is not None


def test_stop_is_confirmed_only_by_zero_requested_speeds() -> None:
    assert obeys_stop({39: 0, 40: 0, 41: 0, 42: 0})
    assert not obeys_stop({39: 0, 40: 0, 41: 0, 42: 12})
    assert not obeys_stop({39: 0, 40: 0})  # a frame without 41/42 proves nothing


def test_verified_stop_recovers_a_robot_switched_to_another_baud() -> None:
    """A Baud command the host never meant (a corrupted Drive Direct): the robot goes deaf at 19200;
    the recovery finds it at that rate, brings it back to 115200 and confirms the stop."""
    port = serial.serial_for_url("createsim://?model=create2", baudrate=115200, timeout=0.1)
    create = Create(port, "create2")
    create.connect()
    create.safe()
    create.drive_direct(0.2, 0.2)
    create.send_raw(bytes([129, 7]))  # Baud 19200, as a corrupted opcode would do
    port.clock.sleep(0.2)
    check = verified_stop(create)
    assert check.confirmed, check.tried
    assert any("19200" in step for step in check.tried)
    assert port.sim.firmware.baud == 115200
    port.sim.run_until(port.sim.time_s + 1.0)
    assert port.sim.truth.left_mps == 0.0 and port.sim.truth.right_mps == 0.0
    create.close()


def test_verified_stop_says_so_when_the_robot_is_gone() -> None:
    port = serial.serial_for_url("createsim://?model=create2&disconnect_at=0.5", baudrate=115200, timeout=0.1)
    create = Create(port, "create2")
    create.connect()
    create.safe()
    create.drive_direct(0.2, 0.2)
    port.clock.sleep(0.6)
    check = verified_stop(create)
    assert not check.confirmed and check.tried
    assert check.describe().startswith("Drive Direct 0") and "lost" in check.describe()
    create.close()


def _outcome(run) -> str:
    """What happened to the robot, from the simulator's truth one second after the run ended."""
    sim = run.sim
    sim.run_until(sim.time_s + 1.0)
    moving = max(abs(sim.truth.left_mps), abs(sim.truth.right_mps)) > 1e-3
    warned = run.result.exit_code == 3 and "may still be moving" in run.result.message()
    if warned:
        return "warned"
    return "BAD" if moving else f"exit {run.result.exit_code}"


@pytest.mark.parametrize("model", ["create1", "create2"])
@pytest.mark.parametrize("fault", ["in_corrupt_rate=0.01", "in_drop_rate=0.005", "in_corrupt_rate=0.002"])
def test_seeded_host_byte_faults_never_leave_the_robot_moving_silently(model: str, fault: str) -> None:
    outcomes = []
    for seed in range(3):
        try:
            run = run_on_sim(BY_MODEL[model], fault, seed=seed)
        except CreateVcError as error:  # refused before the loop: the robot never moved
            outcomes.append(f"refused: {error.exit_code}")
            continue
        outcomes.append(_outcome(run))
        if run.result.exit_code in (0, 1):
            assert run.result.stop_code != "unconfirmed"
    assert "BAD" not in outcomes, outcomes


def test_a_misparsed_command_is_caught_by_the_echo_check() -> None:
    """Across a few seeded corrupted links, at least one run ends with "the robot is not obeying"."""
    reasons = []
    for seed in range(6):
        try:
            run = run_on_sim(BY_MODEL["create2"], "in_corrupt_rate=0.002", seed=seed)
        except CreateVcError:
            continue
        reasons.append(run.result.stop_code)
        if run.result.stop_code == "not_obeying":
            assert "the robot is not obeying: sent" in run.result.reason
            break
    assert "not_obeying" in reasons, reasons


def test_stop_constant_is_drive_direct_zero() -> None:
    assert STOP.left_mm_s == 0 and STOP.right_mm_s == 0
