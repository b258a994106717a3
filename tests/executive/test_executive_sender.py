"""Command selection and refresh: the OI command a controller command becomes, and when it is (re)sent."""

from __future__ import annotations

import math

import pytest

from create_vc.driver.frames import SensorFrame
from create_vc.driver.motion import STOP, drive_command, drive_direct_command, spin_command
from create_vc.executive.controller import Command
from create_vc.executive.dither import WheelDither
from create_vc.executive.executive import _Sender, to_drive_command
from create_vc.executive.monitor import frame_fault
from firmware_protocol.models import Mode

H = 0.1175


def test_drive_radius_special_values_and_the_2_m_limit_without_a_jump() -> None:
    assert to_drive_command(Command("drive", 0.2, 0.0), H) == drive_command(0.2, math.inf)  # straight code
    assert to_drive_command(Command("drive", 0.2, 1.0), H) == drive_command(0.2, 1.0)  # radius 1000 mm
    assert to_drive_command(Command("spin", wheel_mps=-0.1), H) == spin_command(-0.1)  # radius -1 code
    assert to_drive_command(Command("stop"), H) == STOP
    # just inside and just beyond the firmware's 2000 mm: the wheel speeds are continuous across
    inside = to_drive_command(Command("drive", 0.3, 0.5001), H).wheel_speeds_mps(2 * H)
    beyond = to_drive_command(Command("drive", 0.3, 0.4999), H).wheel_speeds_mps(2 * H)
    assert inside == pytest.approx(beyond, abs=1.5e-3)
    # a very gentle curve is not rounded to straight nor to 2 m: Drive Direct carries it
    gentle = to_drive_command(Command("drive", 0.3, 0.05), H)
    assert gentle == drive_direct_command(0.3 * (1 - 0.05 * H), 0.3 * (1 + 0.05 * H))


class _FakeCreate:
    def __init__(self) -> None:
        self.calls: list[tuple[str, tuple]] = []

    def __getattr__(self, name: str):
        def call(*args):
            self.calls.append((name, args))
            return {
                "drive": drive_command,
                "spin": spin_command,
                "drive_direct": drive_direct_command,
                "stop": lambda: STOP,
            }[name](*args)

        return call


def test_sender_sends_changes_at_once_and_refreshes_unchanged_commands() -> None:
    fake = _FakeCreate()
    sender = _Sender(fake, refresh_s=0.2, half_track_m=H, speed_step_mps=0.0)  # type: ignore[arg-type]
    cmd = Command("drive", 0.2, 0.0)
    sent = [sender.send(cmd, i * 0.015)[1] for i in range(30)]
    # sent at t = 0, then again once 0.2 s have passed (every 14th frame), not in between
    assert sent[0] and not any(sent[1:14]) and sent[14] and not any(sent[15:28]) and sent[28]
    assert sender.send(Command("drive", 0.201, 0.0), 30 * 0.015)[1]  # a change goes out at once


@pytest.mark.parametrize("v, kappa", [(0.2, 0.3), (0.25, -0.1), (0.1, 2.0), (0.4, 0.0), (0.05, -1.0)])
def test_dither_wheels_are_steps_and_average_the_request(v: float, kappa: float) -> None:
    step = 0.0285
    dither = WheelDither(step, H)
    pairs = [dither.wheels(v, kappa) for _ in range(400)]
    for left, right in pairs:
        assert left / step == pytest.approx(round(left / step), abs=1e-9)
        assert right / step == pytest.approx(round(right / step), abs=1e-9)
        assert -step - 1e-12 <= (left + right) / 2 - v <= step / 2 + 1e-12  # never more than half a step fast
    mean_diff = sum(right - left for left, right in pairs) / len(pairs)
    assert mean_diff == pytest.approx(2 * v * kappa * H, abs=step / 100)
    mean_speed = sum(left + right for left, right in pairs) / (2 * len(pairs))
    assert mean_speed == pytest.approx(v, abs=step / 20)


def test_frame_faults() -> None:
    ok = SensorFrame(0.0, {7: 0, 9: 0, 10: 0, 11: 0, 12: 0, 35: 2})
    assert frame_fault(ok, Mode.SAFE) is None
    assert frame_fault(SensorFrame(0.0, {7: 0b10, 35: 2}), Mode.SAFE).code == "bump"
    assert "left" in frame_fault(SensorFrame(0.0, {7: 0b10, 35: 2}), Mode.SAFE).detail
    assert frame_fault(SensorFrame(0.0, {7: 0b1000, 35: 2}), Mode.SAFE).code == "wheel_drop"
    assert frame_fault(SensorFrame(0.0, {7: 0, 10: 1, 35: 2}), Mode.SAFE).code == "cliff"
    passive = frame_fault(SensorFrame(0.0, {7: 0, 35: 1}), Mode.SAFE)
    assert passive.code == "mode" and "PASSIVE" in passive.detail
    assert frame_fault(SensorFrame(0.0, {7: 0, 35: 3}), Mode.FULL) is None
