"""Calibration on the simulator recovers wheel-scale and wheel-base errors the encoders cannot see.

The simulator's ground truth is the measurement (what `create-vc calibrate --sim` does). Tolerances:
Create 2 parameters within 0.2 % of the injected ones, with slip, a 3 % motor gain and 15 ms latency as
well: a tenth of the smallest injected error, and what keeps a 3 m run's heading drift under ~1.5°.
Create 1 within 1 %: its odometry sees only truncated distance and angle counters read every 0.5 s
and 3 s (driver/odometry.py), so each run's recorded travel is itself off by up to a degree, and a 1°
heading error over the 1 m straight run is the bend of a 2·b·(17 mm)/L² ≈ 0.9 % wheel ratio.
"""

from __future__ import annotations

import pytest

from create_vc.calibration.measure import sim_measure
from create_vc.calibration.session import calibrate, mark_ahead_m
from create_vc.driver import Create
from firmware_protocol.robot_spec import robot_spec
from tests.support.sim import open_sim

NOISE = {"slip": 0.005, "gain_left": 1.03, "latency": 0.015}

CASES = [
    ("create2", {"scale_left": 1.03}, 0.002),
    ("create2", {"scale_right": 0.97}, 0.002),
    ("create2", {"base_scale": 1.03}, 0.002),
    ("create2", {"base_scale": 0.97}, 0.002),
    ("create2", {"scale_left": 1.02, "scale_right": 0.985, "base_scale": 1.025, **NOISE}, 0.002),
    ("create1", {"scale_left": 1.03, "base_scale": 0.97}, 0.01),
    ("create1", {"scale_right": 1.02, "base_scale": 1.03, **NOISE}, 0.01),
]


@pytest.mark.slow
@pytest.mark.parametrize(("model", "errors", "tolerance"), CASES)
def test_recovers_injected_errors(model: str, errors: dict[str, float], tolerance: float) -> None:
    port = open_sim(model, timeout=0.1, seed=7, **errors)
    create = Create(port, model)
    create.connect()
    try:
        measure, place = sim_measure(port.sim, mark_ahead_m(model))
        result = calibrate(create, side_m=1.0, runs=1, measure=measure, place=lambda _p, _n: place())
    finally:
        create.close()
    profile = result.profile
    nominal = robot_spec(model).wheel_base_m
    assert profile.wheel_scale_left == pytest.approx(errors.get("scale_left", 1.0), rel=tolerance)
    assert profile.wheel_scale_right == pytest.approx(errors.get("scale_right", 1.0), rel=tolerance)
    assert profile.wheel_base_m == pytest.approx(nominal * errors.get("base_scale", 1.0), rel=tolerance)
    before = max(r.error_m for r in result.calibration_runs)
    after = max(r.error_m for r in result.verification_runs)
    assert before > 0.05  # a 3 % error is tens of cm after a 1 m square
    assert after < (0.01 if model == "create2" else 0.03)
    assert profile.margin_per_m >= 0.002
    # The link's round trip is recorded: at least the simulated link's command delay, and not absurd.
    assert profile.link_latency_s is not None
    assert errors.get("latency", 0.0) <= profile.link_latency_s < errors.get("latency", 0.0) + 0.01
    assert not port.sim.physics.left_mps and not port.sim.physics.right_mps  # left at rest
