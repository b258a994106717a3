"""The maximal velocity profile: hand-computed trapezoids and triangles, bang-bang and maximality."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.errors import PlanningError
from create_vc.planner.profile import interval_accelerations, max_velocity_profile, profile_times


def _grid(length: float, step: float = 0.01) -> np.ndarray:
    return np.linspace(0.0, length, round(length / step) + 1)


def _reference_profile(s, lim, a, d, v0=0.0, v1=0.0):
    """Independent loop implementation of the forward/backward passes, for comparison."""
    u = [v0 * v0]
    for i in range(1, len(s)):
        cap = lim[i] ** 2 if i < len(s) - 1 else v1 * v1
        u.append(min(cap, u[-1] + 2 * a * (s[i] - s[i - 1])))
    for i in range(len(s) - 2, -1, -1):
        u[i] = min(u[i], u[i + 1] + 2 * d * (s[i + 1] - s[i]))
    return np.sqrt(np.array(u))


def test_trapezoid_time_matches_hand_computation() -> None:
    # a = d = 0.1, v_max = 0.2: 2 s and 0.2 m to accelerate, the same to brake, 1.6 m cruise in 8 s.
    s = _grid(2.0)
    v = max_velocity_profile(s, np.full(s.size, 0.2), 0.1, 0.1)
    t = profile_times(s, v)
    assert t[-1] == pytest.approx(12.0, abs=1e-9)
    assert v[0] == 0.0 and v[-1] == 0.0
    assert np.max(v) == pytest.approx(0.2)
    # Halfway through the acceleration phase (s = 0.1 m) the robot is at v = √(2·0.1·0.1), t = √2 s.
    k = int(np.argmin(np.abs(s - 0.1)))
    assert v[k] == pytest.approx(math.sqrt(0.02), rel=1e-12)
    assert t[k] == pytest.approx(math.sqrt(2.0), rel=1e-9)


def test_triangle_time_matches_hand_computation() -> None:
    # 0.4 m with a = d = 0.1 and a high cap: peak 0.2 m/s at the middle, 2 s up and 2 s down.
    s = _grid(0.4)
    v = max_velocity_profile(s, np.full(s.size, 0.5), 0.1, 0.1)
    assert np.max(v) == pytest.approx(0.2, rel=1e-12)
    assert profile_times(s, v)[-1] == pytest.approx(4.0, rel=1e-9)


def test_asymmetric_accel_and_decel() -> None:
    # a = 0.2, d = 0.1 on 0.6 m: v_peak² (1/(2a) + 1/(2d)) = 0.6 → v_peak² = 0.08 at s = 0.2 m.
    s = _grid(0.6)
    v = max_velocity_profile(s, np.full(s.size, 1.0), 0.2, 0.1)
    peak = math.sqrt(0.08)
    assert np.max(v) == pytest.approx(peak, rel=1e-12)
    assert s[int(np.argmax(v))] == pytest.approx(0.2)
    assert profile_times(s, v)[-1] == pytest.approx(peak / 0.2 + peak / 0.1, rel=1e-9)


def test_dip_in_the_limit_is_met_by_braking_ahead_of_it() -> None:
    s = _grid(3.0)
    lim = np.full(s.size, 0.4)
    lim[(s > 1.5) & (s < 1.6)] = 0.05
    v = max_velocity_profile(s, lim, 0.1, 0.1)
    assert np.all(v <= lim + 1e-12)
    acc = interval_accelerations(s, v)
    assert np.min(acc) == pytest.approx(-0.1, abs=1e-9)
    assert np.max(acc) == pytest.approx(0.1, abs=1e-9)


def test_nonzero_end_speeds() -> None:
    s = _grid(1.0)
    v = max_velocity_profile(s, np.full(s.size, 0.3), 0.1, 0.1, v_start=0.3, v_end=0.1)
    assert v[0] == 0.3 and v[-1] == 0.1


def test_zero_limit_inside_the_path_is_an_error() -> None:
    s = _grid(1.0)
    lim = np.full(s.size, 0.3)
    lim[50] = 0.0
    with pytest.raises(PlanningError, match="touches an obstacle"):
        max_velocity_profile(s, lim, 0.1, 0.1)


def test_rest_over_an_interval_is_an_error_for_the_times() -> None:
    with pytest.raises(PlanningError, match="at rest"):
        profile_times(np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.0, 1.0]))


def test_bad_grids_are_rejected() -> None:
    with pytest.raises(PlanningError):
        max_velocity_profile(np.array([0.0, 0.0, 1.0]), np.ones(3), 0.1, 0.1)
    with pytest.raises(PlanningError):
        max_velocity_profile(np.array([0.0]), np.ones(1), 0.1, 0.1)
    with pytest.raises(PlanningError):
        max_velocity_profile(np.array([0.0, 1.0]), np.ones(2), 0.0, 0.1)


@settings(max_examples=60, deadline=None)
@given(
    data=st.lists(st.floats(0.02, 0.6), min_size=3, max_size=60),
    steps=st.lists(st.floats(0.002, 0.2), min_size=59, max_size=59),
    accel=st.floats(0.02, 1.0),
    decel=st.floats(0.02, 1.0),
)
def test_profile_is_feasible_bang_bang_and_maximal(data, steps, accel, decel) -> None:
    lim = np.array(data)
    s = np.concatenate(([0.0], np.cumsum(steps[: lim.size - 1])))
    v = max_velocity_profile(s, lim, accel, decel)
    assert v[0] == 0.0 and v[-1] == 0.0
    assert np.all(v <= lim + 1e-12)
    acc = interval_accelerations(s, v)
    tol = 1e-9 * max(1.0, float(s[-1]))
    assert np.all(acc <= accel * (1 + 1e-9) + tol) and np.all(acc >= -decel * (1 + 1e-9) - tol)
    # Bang-bang: each interval is at full acceleration, full braking, or touches the limit curve,
    # except where acceleration switches to braking inside an interval (the grid does not hold the
    # switch point): there the left end is still on the accelerating curve and the right end already on
    # the braking one.
    on_limit = np.abs(v - lim) <= 1e-9
    on_limit[0] = on_limit[-1] = True  # the rest constraints at both ends act as limits
    full = (np.abs(acc - accel) <= 1e-6 * accel + tol) | (np.abs(acc + decel) <= 1e-6 * decel + tol)
    fwd = _reference_profile(s, lim, accel, 1e12)  # forward pass only (braking unlimited)
    switch = (np.abs(v[:-1] - fwd[:-1]) <= 1e-9) & (v[1:] < fwd[1:] - 1e-12)
    assert np.all(full | on_limit[:-1] | on_limit[1:] | switch)
    assert np.count_nonzero(~(full | on_limit[:-1] | on_limit[1:])) <= np.count_nonzero(switch)
    # Maximal: equal to an independent loop implementation of the two passes.
    np.testing.assert_allclose(v, _reference_profile(s, lim, accel, decel), rtol=1e-9, atol=1e-9)
    # Times are increasing and finite.
    t = profile_times(s, v)
    assert np.all(np.diff(t) > 0.0) and math.isfinite(t[-1])
