"""Packet 35 decoding with the +1 firmware workaround, and SensorFrame views."""

from __future__ import annotations

from create_vc.driver.frames import SensorFrame
from create_vc.driver.modes import ModeReader
from firmware_protocol.models import Mode


def test_plain_reports_pass_through() -> None:
    reader = ModeReader()
    assert [reader.decode(raw) for raw in (0, 1, 2, 3)] == [Mode.OFF, Mode.PASSIVE, Mode.SAFE, Mode.FULL]
    assert reader.offset == 0
    assert reader.decode(5) is None and reader.decode(-1) is None


def test_a_report_of_four_latches_the_offset() -> None:
    reader = ModeReader()
    assert reader.decode(4) is Mode.FULL
    assert reader.offset == 1
    assert reader.decode(2) is Mode.PASSIVE
    assert reader.decode(0) is Mode.OFF  # +1 firmware never sends 0, so 0 is taken as it is


def test_expected_plus_one_needs_confirmation() -> None:
    reader = ModeReader()
    assert reader.suspects_offset(2, Mode.PASSIVE)
    assert reader.offset == 0
    reader.confirm_offset()
    assert reader.decode(2) is Mode.PASSIVE
    assert not reader.suspects_offset(3, Mode.SAFE)  # already latched


def test_forced_settings() -> None:
    always = ModeReader(True)
    assert always.decode(3) is Mode.SAFE and always.decode(4) is Mode.FULL
    never = ModeReader(False)
    assert never.decode(4) is None and never.decode(3) is Mode.FULL
    assert not never.suspects_offset(2, Mode.PASSIVE)
    never.confirm_offset()
    assert never.offset == 0


def test_sensor_frame_views() -> None:
    frame = SensorFrame(1.0, {7: 0b01110, 9: 0, 10: 1, 11: 0, 12: 0, 35: 3})
    assert frame.bumps.bump_left and not frame.bumps.bump_right
    assert frame.wheel_drop and frame.cliff and frame.mode is Mode.FULL
    quiet = SensorFrame(2.0, {7: 0, 35: 3}, mode_offset=1)
    assert not quiet.cliff and not quiet.wheel_drop and quiet.mode is Mode.SAFE
    assert SensorFrame(3.0, {}).mode is None
    assert SensorFrame(3.0, {7: 0b10000}).wheel_drop  # Create 1 caster drop
