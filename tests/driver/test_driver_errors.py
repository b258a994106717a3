"""Driver failures that need no simulator: missing devices, silent ports, dead ports, bad settings."""

from __future__ import annotations

import pytest
import serial

from create_vc.driver import ConnectionLost, Create, NoAnswer
from create_vc.errors import DeviceError, InputError


def test_missing_device_is_a_device_error_naming_it() -> None:
    with pytest.raises(DeviceError, match="/dev/does-not-exist.*no such device") as info:
        Create("/dev/does-not-exist")
    assert info.value.exit_code == 3 and "\n" not in str(info.value)


def test_a_port_that_only_echoes_gives_no_answer_with_the_likely_causes() -> None:
    # loop:// echoes our own bytes back, like a cable with TX tied to RX and no robot.
    with pytest.raises(NoAnswer) as info:
        with Create("loop://", model="create1", timeout_s=0.02):
            pass
    message = str(info.value)
    assert "loop://" in message and "create1 at 57600 baud" in message
    for cause in ("model or baud", "19200", "sleeping", "cable"):
        assert cause in message
    assert "\n" not in message


def test_close_is_idempotent_and_survives_a_dead_port() -> None:
    port = serial.serial_for_url("loop://", timeout=0.01)
    robot = Create(port, timeout_s=0.01)
    port.close()  # the port dies under the driver
    robot.close()
    robot.close()
    assert robot.closed
    with pytest.raises(DeviceError, match="closed"):
        robot.drive(0.1, 1.0)


def test_write_on_a_dead_port_is_connection_lost() -> None:
    port = serial.serial_for_url("loop://", timeout=0.01)
    robot = Create(port, timeout_s=0.01)
    port.close()
    with pytest.raises(ConnectionLost, match="loop://"):
        robot.spin(0.1)
    robot.close()


def test_bad_settings_are_input_errors() -> None:
    with pytest.raises(InputError, match="model"):
        Create("loop://", model="roomba")
    with pytest.raises(InputError, match="baud"):
        Create("loop://", baud=12345)
