"""The independent plan check of tests/support/plan_check.py can fail: each promise broken on purpose."""

from __future__ import annotations

import math

import numpy as np

from create_vc.mission import Mission, Pose, Robot, World
from tests.support.plan_check import check_samples, check_states, exact_clearance

ROBOT = Robot(model="create2", radius_m=0.17, max_speed_mps=0.5, accel_mps2=0.1, decel_mps2=0.1)
ROOM = Mission(
    ROBOT,
    World(((0, 0), (4, 0), (4, 2), (0, 2)), (((2.0, 1.5), (2.5, 1.5), (2.5, 2.0), (2.0, 2.0)),)),
    Pose(0.5, 1.0),
    Pose(3.5, 1.0),
    name="room",
)


def _straight(v_of_t, t_end: float, dt: float = 0.05) -> np.ndarray:
    """States along y = 1 from x = 0.5 with speed v(t), positions by integrating it (trapezoid)."""
    t = np.arange(0.0, t_end + 1e-9, dt)
    v = np.array([v_of_t(x) for x in t])
    x = 0.5 + np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))))
    return np.column_stack((t, x, np.ones_like(t), np.zeros_like(t), v))


def test_clearance_is_the_exact_distance_minus_the_radius() -> None:
    c = exact_clearance(ROOM, np.array([[1.0, 1.0], [2.25, 1.0], [2.25, 1.7], [-1.0, 1.0]]))
    assert c[0] == np.float64(1.0 - 0.17)
    assert math.isclose(c[1], 0.5 - 0.17)
    assert c[2] == -math.inf and c[3] == -math.inf  # inside the box, outside the room


def test_a_gentle_trapezoid_passes() -> None:
    states = _straight(lambda t: min(0.1 * t, 0.2, max(0.0, 0.1 * (12.0 - t))), 12.0)
    _, acc, dec, _, found = check_states(ROOM, states)
    assert not found, found
    assert math.isclose(acc, 0.1, rel_tol=1e-9) and math.isclose(dec, 0.1, rel_tol=1e-9)


def test_too_hard_an_acceleration_fails() -> None:
    states = _straight(lambda t: min(0.15 * t, 0.2, max(0.0, 0.1 * (12.0 - t))), 12.0)
    assert any("acceleration" in m for m in check_states(ROOM, states)[4])


def test_too_fast_toward_a_wall_fails() -> None:
    # 0.45 m/s needs 1.01 m to stop; passing under the box (x ≥ 2) the clearance is only 0.33 m.
    states = _straight(lambda t: min(0.1 * t, 0.45), 6.0)
    found = check_states(ROOM, states)[4]
    assert any("braking margin" in m for m in found), found


def test_speeds_that_understate_the_motion_fail() -> None:
    states = _straight(lambda t: min(0.1 * t, 0.2), 4.0)
    states[:, 4] *= 0.5  # the states move twice as far as their speeds allow
    assert any("faster than its speeds" in m for m in check_states(ROOM, states)[4])


def test_samples_must_be_close_rest_at_the_ends_and_reach_the_goal() -> None:
    states = _straight(lambda t: min(0.1 * t, 0.2), 4.0)
    gap, found = check_samples(ROOM, states[::2])
    assert gap > 0.05
    assert any("apart" in m for m in found)
    assert any("rest" in m for m in found)
    assert any("goal" in m for m in found)
