"""Trajectories end to end on synthetic clearance fields: times, turns, samples and certification."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from create_vc.braking import braking_distance
from create_vc.errors import PlanningError
from create_vc.mission import Robot
from create_vc.planner.trajectory import (
    ArcSegment,
    TurnInPlace,
    build_trajectory,
    certify,
    r_min,
    require_certified,
    turn_duration_s,
)

ROBOT = Robot(
    model="create2", radius_m=0.17, max_speed_mps=0.2, accel_mps2=0.1, decel_mps2=0.1, min_turn_radius_m=0.3
)


class OpenField:
    def clearance(self, points):
        return np.full(np.asarray(points).reshape(-1, 2).shape[0], 5.0)


class Corridor:
    """A corridor along x between walls at y = 0 and y = width (point robot, no radius)."""

    def __init__(self, width: float) -> None:
        self.width = width

    def clearance(self, points):
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.minimum(p[:, 1], self.width - p[:, 1])


def test_straight_run_is_the_hand_computed_trapezoid() -> None:
    tr = build_trajectory([[0.0, 0.0], [2.0, 0.0]], OpenField(), ROBOT)
    assert tr.travel_time_s == pytest.approx(12.0, abs=1e-9)
    assert tr.length_m == pytest.approx(2.0)
    assert tr.max_speed_mps == pytest.approx(0.2)
    assert tr.mean_speed_mps == pytest.approx(2.0 / 12.0)


def test_start_turn_adds_the_spin_time_and_is_at_rest() -> None:
    tr = build_trajectory([[0.0, 0.0], [2.0, 0.0]], OpenField(), ROBOT, start_heading_rad=math.pi / 2)
    turn = tr.segments[0]
    assert isinstance(turn, TurnInPlace) and turn.sweep_rad == pytest.approx(-math.pi / 2)
    # Create 2: half wheel base 0.1175 m, wheel accel 0.1 → α = 0.851 rad/s²; a 90° spin is triangular.
    alpha = 0.1 / 0.1175
    assert turn_duration_s(math.pi / 2, ROBOT) == pytest.approx(2 * math.sqrt((math.pi / 2) / alpha))
    assert tr.travel_time_s == pytest.approx(12.0 + 2 * math.sqrt((math.pi / 2) / alpha), abs=1e-9)
    samples = tr.sample()
    during = samples[samples[:, 0] <= turn_duration_s(math.pi / 2, ROBOT)]
    assert np.all(during[:, 4] == 0.0)
    np.testing.assert_allclose(during[:, 1:3], 0.0, atol=1e-12)
    assert np.all(np.diff(during[:, 3]) <= 1e-12)  # clockwise, monotone
    assert during[0, 3] == pytest.approx(math.pi / 2)


def test_goal_heading_adds_a_final_turn() -> None:
    tr = build_trajectory([[0.0, 0.0], [2.0, 0.0]], OpenField(), ROBOT, goal_heading_rad=math.pi)
    assert isinstance(tr.segments[-1], TurnInPlace)
    assert tr.sample()[-1, 3] == pytest.approx(math.pi)


def test_samples_are_at_most_50_ms_apart_and_consistent_with_the_profile() -> None:
    tr = build_trajectory([[0.0, 0.0], [1.0, 0.0], [1.0, 1.5]], OpenField(), ROBOT, start_heading_rad=1.0)
    samples = tr.sample(0.05)
    assert samples[0, 0] == 0.0 and samples[-1, 0] == pytest.approx(tr.travel_time_s)
    assert np.max(np.diff(samples[:, 0])) <= 0.05 + 1e-12
    assert samples[0, 4] == 0.0 and samples[-1, 4] == 0.0
    np.testing.assert_allclose(samples[-1, 1:3], [1.0, 1.5], atol=1e-9)
    # Distance covered between samples matches the mean of the speeds (constant acceleration).
    fine = tr.sample(0.002)
    step = np.hypot(*np.diff(fine[:, 1:3], axis=0).T)
    expected = 0.5 * (fine[:-1, 4] + fine[1:, 4]) * np.diff(fine[:, 0])
    assert np.max(np.abs(step - expected)) < 2e-5


def test_speed_respects_the_clearance_limit_in_a_narrow_corridor() -> None:
    field = Corridor(0.02)
    tr = build_trajectory([[0.0, 0.01], [1.0, 0.01]], field, ROBOT)
    # c = 0.01 m → v_lim = √(2·0.1·0.01) ≈ 0.0447 m/s, less the half-step interval bound.
    assert tr.max_speed_mps <= math.sqrt(2 * 0.1 * 0.01) + 1e-12
    cert = certify(tr, field, ROBOT)
    assert cert.ok, cert.violations
    assert cert.min_braking_margin >= -1e-9


def test_certificate_of_a_built_trajectory() -> None:
    tr = build_trajectory([[0.0, 0.0], [1.0, 0.0], [1.0, 1.5]], OpenField(), ROBOT)
    cert = certify(tr, OpenField(), ROBOT)
    assert cert.ok, cert.violations
    assert cert.max_accel == pytest.approx(0.1) and cert.max_decel == pytest.approx(0.1)
    assert cert.max_curvature_ratio == pytest.approx(1.0)  # the 0.3 m arc at min_turn_radius
    assert cert.samples_checked > 2 * tr.s.size
    d = cert.to_dict()
    assert d["ok"] is True and set(d) >= {"min_braking_margin", "max_accel", "max_decel", "samples_checked"}


def test_certification_catches_a_too_fast_profile() -> None:
    field = Corridor(0.1)
    tr = build_trajectory([[0.0, 0.05], [2.0, 0.05]], field, ROBOT)
    fast = dataclasses.replace(tr, v=tr.v * 1.2)
    cert = certify(fast, field, ROBOT)
    assert not cert.ok
    assert cert.min_braking_margin < 0.0
    assert any("braking margin" in v for v in cert.violations)
    assert any("acceleration" in v for v in cert.violations)
    with pytest.raises(PlanningError, match="fails certification: braking margin"):
        require_certified(cert, "test plan")


def test_lateral_acceleration_limits_speed_on_arcs() -> None:
    robot = dataclasses.replace(ROBOT, max_speed_mps=0.5, max_lateral_accel_mps2=0.05)
    tr = build_trajectory([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]], OpenField(), robot)
    arcs = [g for g in tr.segments if isinstance(g, ArcSegment)]
    assert len(arcs) == 1
    arc = arcs[0]
    s0 = tr.drive_segments[0].length_m
    on_arc = (tr.s >= s0) & (tr.s <= s0 + arc.length_m)
    assert np.all(tr.v[on_arc] <= math.sqrt(0.05 * arc.radius_m) + 1e-12)
    # The radius was chosen from the speed reachable at the corner: larger than min_turn_radius.
    assert arc.radius_m > 0.3
    cert = certify(tr, OpenField(), robot)
    assert cert.ok, cert.violations
    assert cert.max_curvature_ratio <= 1.0 + 1e-9
    assert r_min(np.array([0.5]), robot)[0] == pytest.approx(5.0)


def test_braking_margin_holds_between_grid_samples() -> None:
    # The limit uses an interval lower bound of the clearance, so points between samples hold too.
    field = Corridor(0.3)
    tr = build_trajectory([[0.0, 0.1], [2.0, 0.2]], field, ROBOT, grid_step_m=0.05)
    s = np.linspace(0.0, tr.length_m, 20001)
    pts = tr.pose_at_s(s)[:, :2]
    margin = field.clearance(pts) - braking_distance(tr.speed_at_s(s), ROBOT.decel_mps2)
    assert np.min(margin) >= -1e-12


class WallEnd:
    """Clearance to a thin wall along y = 0.1 ending at x = 0.9 (point robot)."""

    def clearance(self, points):
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        dx = np.maximum(p[:, 0] - 0.9, 0.0)
        return np.hypot(dx, p[:, 1] - 0.1)


def test_stop_and_turn_corner_brings_the_robot_to_rest() -> None:
    field = WallEnd()
    tr = build_trajectory([[0.0, 0.0], [1.1, 0.0], [1.1, 0.2], [0.0, 0.2]], field, ROBOT)
    turns = [g for g in tr.segments if isinstance(g, TurnInPlace)]
    assert len(turns) == 2
    cert = certify(tr, field, ROBOT)
    assert cert.ok, cert.violations
    # The robot is at rest at each turn: two interior zero-length intervals at v = 0.
    spin = np.flatnonzero(np.diff(tr.s) == 0.0)
    assert spin.size == 2 and np.all(tr.v[spin] == 0.0) and np.all(tr.v[spin + 1] == 0.0)
    samples = tr.sample()
    assert np.max(np.diff(samples[:, 0])) <= 0.05 + 1e-12
    np.testing.assert_allclose(samples[-1, 1:3], [0.0, 0.2], atol=1e-9)


class LyingField:
    """A clearance engine that over-reports by 5 cm (what a broken fast path would do)."""

    def __init__(self, field) -> None:
        self.field = field

    def clearance(self, points):
        return self.field.clearance(points) + 0.05


def test_certification_cross_checks_the_fast_engine_against_the_reference() -> None:
    field = Corridor(0.1)
    tr = build_trajectory([[0.0, 0.05], [2.0, 0.05]], field, ROBOT)
    assert certify(tr, field, ROBOT, fast=field).ok
    cert = certify(tr, field, ROBOT, fast=LyingField(field))
    assert not cert.ok
    assert any("disagree" in v for v in cert.violations)


def test_sampled_headings_follow_the_direction_of_motion() -> None:
    tr = build_trajectory([[0.0, 0.0], [1.0, 0.0], [1.0, 1.5], [0.2, 1.8]], OpenField(), ROBOT)
    fine = tr.sample(0.002)
    moving = fine[1:, 4] > 0.05
    step = np.diff(fine[:, 1:3], axis=0)
    direction = np.arctan2(step[:, 1], step[:, 0])
    mid_heading = np.angle(np.exp(1j * fine[:-1, 3]) + np.exp(1j * fine[1:, 3]))
    err = np.angle(np.exp(1j * (direction - mid_heading)))
    assert np.max(np.abs(err[moving])) < 1e-3
    # Curvature along the path: 0 on lines, 1/R on arcs, never above 1/min_turn_radius.
    kappa = np.abs(tr.curvature_at_s(tr.s))
    assert np.max(kappa) == pytest.approx(1 / 0.3)
    assert np.min(kappa) == 0.0
