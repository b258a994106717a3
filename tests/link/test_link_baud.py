"""Baud: the search at connect, the switch back, --baud, stream sets sized to the 15 ms budget."""

from __future__ import annotations

import pytest

from create_vc.driver import Create, NoAnswer
from create_vc.driver.stream_reader import stream_budget_bytes
from create_vc.errors import InputError
from firmware_protocol.robot_spec import robot_spec
from firmware_protocol.stream import frame_size
from tests.support.sim import open_sim


@pytest.mark.parametrize("model", ["create1", "create2"])
def test_a_robot_left_at_19200_is_switched_back_with_a_warning(model: str) -> None:
    port = open_sim(model, baud=19200)
    warnings: list[str] = []
    with Create(port, model=model, warn=warnings.append) as robot:
        default = robot.spec.default_baud
        assert robot.baud == default and port.baudrate == default
        assert robot.query([35]) == {35: 1}
    assert port.sim.firmware.baud == default
    assert len(warnings) == 1 and f"switched it back to {default}" in warnings[0]


@pytest.mark.parametrize("model", ["create1", "create2"])
def test_explicit_19200_streams_a_set_that_fits_and_refuses_one_that_cannot(model: str) -> None:
    port = open_sim(model, baud=19200, baudrate=19200)
    with Create(port, model=model, baud=19200) as robot:
        ids = robot.default_stream_ids
        assert frame_size(model, list(ids)) <= stream_budget_bytes(19200) == 28
        assert {7, 9, 10, 11, 12, 35}.issubset(ids)
        robot.start_stream()
        frames = [robot.read_frame() for _ in range(200)]
        assert robot.stream_stats.corrupt_frames == 0 and all(35 in f.values for f in frames)
        robot.stop_stream()
        with pytest.raises(InputError, match="carries 28"):
            robot.start_stream([100 if model == "create2" else 6])


def test_explicit_baud_does_not_search() -> None:
    port = open_sim("create2", baud=19200)
    with pytest.raises(NoAnswer, match=r"create2 at 115200 baud\)"):
        with Create(port, baud=115200, connect_timeout_s=0.3):
            pass
    assert port.sim.firmware.baud == 19200


def test_no_answer_at_any_rate_lists_the_rates_tried() -> None:
    port = open_sim("create2", brc="none", sleep=1)
    port.clock.sleep(2.0)  # asleep, and no BRC to wake it
    with pytest.raises(NoAnswer, match="at 115200 baud, nor at 19200, 57600 baud"):
        with Create(port, connect_timeout_s=0.3):
            pass


@pytest.mark.parametrize(("robot_model", "asked"), [("create1", "create2"), ("create2", "create1")])
def test_a_robot_at_the_other_models_rate_is_named_and_left_at_its_rate(robot_model: str, asked: str) -> None:
    """The search finds a Create 1 at 57600 when a create2 was asked for (or the reverse): that is the
    wrong --model, so the error names the right one and the robot's rate is not switched."""
    port = open_sim(robot_model, baudrate=robot_spec(asked).default_baud)
    home = port.sim.firmware.baud
    with pytest.raises(NoAnswer, match=f"power-on rate: pass --model {robot_model}"):
        with Create(port, model=asked, connect_timeout_s=0.3):
            pass
    assert port.sim.firmware.baud == home
