"""The driver's one error text for a port it cannot use: the device, the cause, what to check."""

from __future__ import annotations

import pytest

from create_vc.driver import Create
from create_vc.driver.link import search_order
from create_vc.errors import DeviceError
from firmware_protocol.models import Model


def test_a_file_that_is_no_serial_port() -> None:
    with pytest.raises(DeviceError) as info:
        Create("/dev/null")
    message = str(info.value)
    assert message.startswith("cannot open /dev/null: not a serial port") and "create-vc ports" in message
    assert "ioctl" not in message and "\n" not in message


def test_the_search_order_starts_at_the_default_then_19200() -> None:
    assert search_order(Model.CREATE2, 115200) == (115200, 19200, 57600)
    assert search_order(Model.CREATE1, 57600) == (57600, 19200, 115200)
