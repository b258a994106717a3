"""The outer wheel on arcs: the limit curve keeps v·(1 + b/(2R)) ≤ 0.5 m/s and the certificate checks it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.mission import Robot, load_mission
from create_vc.planner import limits as limits_module
from create_vc.planner import plan_mission
from create_vc.planner import trajectory as trajectory_module
from create_vc.planner.trajectory import (
    MAX_WHEEL_SPEED_MPS,
    arc_speed_limit,
    build_trajectory,
    certify,
    outer_wheel_factor,
)

MISSIONS = sorted((Path(__file__).resolve().parents[2] / "missions").glob("*.yaml"))

FAST = Robot(
    model="create1", radius_m=0.17, max_speed_mps=0.5, accel_mps2=0.5, decel_mps2=0.5, min_turn_radius_m=0.3
)


class OpenField:
    def clearance(self, points):
        return np.full(np.asarray(points).reshape(-1, 2).shape[0], 50.0)


# A long run into a right-angle corner and out: a 0.3 m fillet that the robot reaches at full speed.
CORNER = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]]


def _wheel_speeds(tr) -> np.ndarray:
    """Outer wheel speed at every grid sample, from the geometry itself (|κ| b/2 on arcs)."""
    b = trajectory_module.WHEEL_BASE_M[tr.robot.model]
    s = tr.s
    mid = 0.5 * (s[:-1] + s[1:])
    kappa = np.abs(tr.curvature_at_s(mid))
    v_max = np.maximum(tr.v[:-1], tr.v[1:])
    return v_max * (1.0 + 0.5 * b * kappa)


def test_arc_limit_is_the_wheel_formula() -> None:
    # Create 1, b = 0.258 m, R = 0.3 m: 0.5 / (1 + 0.258/0.6) = 0.34965 m/s.
    assert arc_speed_limit(0.3, FAST) == pytest.approx(0.5 / (1.0 + 0.258 / 0.6))
    create2 = Robot(model="create2", min_turn_radius_m=0.3)
    assert arc_speed_limit(0.3, create2) == pytest.approx(0.5 / (1.0 + 0.235 / 0.6))
    assert float(outer_wheel_factor(math.inf, FAST)) == 1.0
    lateral = Robot(model="create1", min_turn_radius_m=0.3, max_lateral_accel_mps2=0.1)
    assert arc_speed_limit(0.3, lateral) == pytest.approx(math.sqrt(0.1 * 0.3))


def test_corner_runs_at_the_wheel_limit_and_certifies() -> None:
    tr = build_trajectory(CORNER, OpenField(), FAST)
    cert = certify(tr, OpenField(), FAST)
    assert cert.ok, cert.violations
    assert cert.max_wheel_speed <= MAX_WHEEL_SPEED_MPS * (1 + 1e-9)
    assert cert.max_wheel_speed == pytest.approx(MAX_WHEEL_SPEED_MPS, abs=1e-6)  # the limit binds
    assert cert.to_dict()["max_wheel_speed"] == cert.max_wheel_speed
    arc_v = tr.v[np.abs(tr.curvature_at_s(tr.s)) > 0]
    assert arc_v.max() == pytest.approx(0.5 / (1.0 + 0.258 / 0.6), abs=1e-6)
    assert np.max(_wheel_speeds(tr)) <= MAX_WHEEL_SPEED_MPS * (1 + 1e-9)


def test_certificate_fails_without_the_wheel_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    # The old limit curve: only √(a_lat·R) on arcs (none here), so the arc is driven at max_speed.
    monkeypatch.setattr(limits_module, "arc_speed_limit", lambda radius_m, robot: math.inf)
    tr = build_trajectory(CORNER, OpenField(), FAST)
    monkeypatch.undo()
    cert = certify(tr, OpenField(), FAST)
    assert not cert.ok
    assert any("outer wheel speed" in v for v in cert.violations)
    # 0.5 m/s on R = 0.3 m needs 0.5·(1 + 0.258/0.6) = 0.715 m/s on the outer wheel.
    assert cert.max_wheel_speed == pytest.approx(0.5 * (1.0 + 0.258 / 0.6), rel=1e-3)


@settings(max_examples=25, deadline=None)
@given(
    radius=st.floats(0.13, 2.0),
    turn_deg=st.floats(20.0, 170.0),
    model=st.sampled_from(["create1", "create2"]),
)
def test_random_corners_respect_the_wheel_limit(radius: float, turn_deg: float, model: str) -> None:
    robot = Robot(model=model, max_speed_mps=0.5, accel_mps2=0.3, decel_mps2=0.3, min_turn_radius_m=radius)
    a = math.radians(turn_deg)
    pts = [[0.0, 0.0], [5.0, 0.0], [5.0 + 5.0 * math.cos(a), 5.0 * math.sin(a)]]
    tr = build_trajectory(pts, OpenField(), robot)
    cert = certify(tr, OpenField(), robot)
    assert cert.ok, cert.violations
    assert np.max(_wheel_speeds(tr)) <= MAX_WHEEL_SPEED_MPS * (1 + 1e-9)


@pytest.mark.parametrize("path", MISSIONS, ids=[p.stem for p in MISSIONS])
def test_every_mission_plan_respects_the_wheel_limit(path: Path) -> None:
    plan = plan_mission(load_mission(path))
    assert plan.certificate.ok
    assert plan.certificate.max_wheel_speed <= MAX_WHEEL_SPEED_MPS * (1 + 1e-9)
    assert np.max(_wheel_speeds(plan.trajectory)) <= MAX_WHEEL_SPEED_MPS * (1 + 1e-9)
    if plan.shortest is not None:
        assert np.max(_wheel_speeds(plan.shortest)) <= MAX_WHEEL_SPEED_MPS * (1 + 1e-9)
