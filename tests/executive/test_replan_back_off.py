"""The re-plan's back-off after a bump, judged by the simulator's truth (issue 18, replan.py _back_off).

A Create 1 stands pressed against a box the mission does not know. Backing off must keep the commanded
speed within the mission's accel and decel (DESIGN: safety rules), end with the wheels stopped (the
firmware's targets, not the executive's belief) and, after a bump, with the bumper released: a leg
started with it pressed would stop for the same bump at once. The simulated bumper closes within 1 mm
of contact; here its switch is given 3 cm of travel (``physics.CONTACT_TOLERANCE_M``), so it releases
only well past a 1 cm back-off, and the back-off must go on to the release, or stop the run where the
rear stops being known clear.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
import serial
import yaml

from create_vc.driver import Create
from create_vc.driver.odometry import Pose2D
from create_vc.executive.replan import Replanner
from create_vc.mission import load_mission
from create_vc.plan_file import plan_file_of
from create_vc.planner import plan_mission
from firmware_protocol.models import Mode
from firmware_protocol.robot_spec import robot_spec

ACCEL = 0.1  # the paper missions' accel and decel (m/s²)
POSE = (1.0, 1.2, 0.0)
BOX_X0 = 1.17  # the box's near face: the rim of the robot (radius 0.17 m) at POSE touches it
TRAVEL_M = 0.03  # the bumper switch's travel given to the simulator here


def _mission(tmp_path: Path) -> Any:
    path = tmp_path / "open.yaml"
    robot = {"model": "create1", "radius": 0.17, "max_speed": 0.3, "accel": ACCEL, "decel": ACCEL}
    path.write_text(
        yaml.safe_dump(
            {
                "name": "open",
                "robot": {**robot, "min_turn_radius": 0.3},
                "world": {"boundary": [[0, 0], [4, 0], [4, 2.4], [0, 2.4]]},
                "start": {"x": POSE[0], "y": POSE[1], "heading": 0},
                "goal": {"x": 0.4, "y": 1.2},
            }
        )
    )
    return load_mission(path)


def _back_off(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    distance_m: float,
    release_within_m: float | None,
    model: str = "create1",
    box_x0: float = BOX_X0,
    travel_m: float = TRAVEL_M,
) -> tuple[Any, Any, Any, list[tuple[float, float]], Replanner]:
    """Back off from POSE (against the box at ``box_x0``): (outcome, the truth at its end, simulator,
    commands sent as (time, speed) after (start, 0), replanner). ``travel_m``: the bumper switch's travel."""
    import create_vc.sim.physics as physics

    monkeypatch.setattr(physics, "CONTACT_TOLERANCE_M", travel_m)
    mission = _mission(tmp_path)
    plan = replace(plan_file_of(plan_mission(mission), "open"), mission=mission)
    box = f"{box_x0},1.0,{box_x0 + 0.3},1.4"
    url = f"createsim://?model={model}&seed=1&start={POSE[0]},{POSE[1]},0&box={box}"
    port = serial.serial_for_url(url, baudrate=robot_spec(model).default_baud, timeout=0.1)
    sim = port.sim
    sent: list[tuple[float, float]] = []
    with Create(port, model) as create:
        create.safe()
        create.start_stream()
        create.odometry.reset(Pose2D(*POSE))
        assert sim.truth.bump_left == sim.truth.bump_right == (box_x0 == BOX_X0)  # pressed head-on?
        drive = create.drive

        def recording(speed_mps: float, radius_m: float) -> Any:
            sent.append((float(create.clock.now()), speed_mps))
            return drive(speed_mps, radius_m)

        create.drive = recording  # type: ignore[method-assign]
        replanner = Replanner(mission, plan)
        sent.append((float(create.clock.now()), 0.0))  # at rest when it begins
        outcome = replanner._back_off(create, POSE, distance_m, Mode.SAFE, release_within_m)
        truth = sim.truth  # before closing the port (its goodbye puts the robot in Passive)
    return outcome, truth, sim, sent, replanner


def _assert_within_accel(sent: list[tuple[float, float]]) -> None:
    """Each command differs from the one before (rest, at first) by at most accel × the time between."""
    previous_t, previous_v = sent[0]
    for t, v in sent[1:]:
        assert abs(v - previous_v) <= ACCEL * max(t - previous_t, 0.015) + 1e-9, (t, v, previous_v)
        previous_t, previous_v = t, v


def test_a_bump_back_off_goes_on_until_the_bumper_has_released(tmp_path, monkeypatch) -> None:
    outcome, truth, sim, sent, replanner = _back_off(tmp_path, monkeypatch, 0.01, 0.2)
    assert outcome is None
    assert not (truth.bump_left or truth.bump_right or truth.in_contact)  # released
    gap = BOX_X0 - (truth.x_m + 0.17)
    assert TRAVEL_M < gap < TRAVEL_M + 0.01  # backed past the release (not the 1 cm asked), not much more
    assert sim.physics.target_left == sim.physics.target_right == 0.0  # the wheels are told to stop
    # Confirmed (packets 39-42 at 0): the wheels spin down from the creep at the motors' rate.
    assert max(abs(truth.left_mps), abs(truth.right_mps)) <= replanner.config.min_back_speed_mps + 0.01
    assert (
        all(v < 0.0 for _, v in sent[1:]) and min(v for _, v in sent) >= -replanner.config.back_off_speed_mps
    )
    _assert_within_accel(sent)
    assert replanner.backed_m == pytest.approx(POSE[0] - truth.x_m, abs=0.005)
    # The creep past the planned 1 cm is at the floor speed (the last 1 cm of it: 0.5 s, 33 frames), so
    # the stop at the release is from the floor, as at the end of any back-off.
    floor = replanner.config.min_back_speed_mps
    assert all(abs(v) == pytest.approx(floor) for t, v in sent if t >= sent[-1][0] - 0.5)


def test_a_bumper_still_pressed_where_the_rear_stops_being_clear_ends_the_run(tmp_path, monkeypatch) -> None:
    outcome, truth, sim, sent, _replanner = _back_off(tmp_path, monkeypatch, 0.01, 0.02)
    assert outcome is not None and outcome.code == "bump" and "still pressed" in outcome.detail
    assert truth.bump_left and truth.bump_right  # it did not release: 3 cm of travel, 2 cm allowed
    assert POSE[0] - truth.x_m <= 0.02 + 0.005  # no further than the rear was known clear
    assert sim.physics.target_left == sim.physics.target_right == 0.0
    assert max(abs(truth.left_mps), abs(truth.right_mps)) <= 0.03  # spinning down from the creep
    _assert_within_accel(sent)


@pytest.mark.parametrize("model", ["create1", "create2"])
def test_a_back_off_keeps_accel_and_decel_and_ends_where_planned(tmp_path, monkeypatch, model) -> None:
    # Nothing touched (the box 5 cm ahead): 0.10 m straight back, a trapezoid at the mission's 0.1 m/s².
    outcome, truth, sim, sent, replanner = _back_off(tmp_path, monkeypatch, 0.10, None, model, BOX_X0 + 0.05)
    assert outcome is None
    assert 0.095 <= POSE[0] - truth.x_m <= 0.105 and abs(truth.y_m - POSE[1]) < 0.002  # straight back
    assert sim.physics.target_left == sim.physics.target_right == 0.0
    _assert_within_accel(sent)
    # Ramped down to about the creep floor before the stop (not a hard stop from speed).
    assert abs(sent[-1][1]) <= replanner.config.min_back_speed_mps + 0.01
    # Accel-bound (0.10 m at 0.1 m/s² up and down peaks at 0.1 m/s): the back_off_speed cap is reached.
    assert min(v for _, v in sent) == pytest.approx(-replanner.config.back_off_speed_mps)


def test_a_long_creep_to_the_release_is_not_taken_for_a_stall(tmp_path, monkeypatch) -> None:
    # A bumper that never releases (its travel beyond the 0.4 m the rear is clear): the creep at the
    # floor speed takes longer than back_off_timeout_s, but it makes progress all the while, so the run
    # ends for the bumper still pressed where the rear stops being clear, not for a stall.
    outcome, truth, sim, sent, replanner = _back_off(tmp_path, monkeypatch, 0.01, 0.4, travel_m=0.6)
    assert outcome is not None and outcome.code == "bump" and "still pressed" in outcome.detail
    assert sent[-1][0] - sent[0][0] > replanner.config.back_off_timeout_s  # longer than the timeout
    assert 0.395 <= POSE[0] - truth.x_m <= 0.405
    assert sim.physics.target_left == sim.physics.target_right == 0.0
    _assert_within_accel(sent)
