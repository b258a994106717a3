"""The early warning's off-path cap (issue 18): a Create 2 sighting beside the path caps the speed at
v_off less half a speed step instead of 0.1 m/s (create_vc/executive/early_warning.py).

Its value is checked against a stop simulated here step by step (not the module's closed form); the
cases the argument does not cover keep 0.1 m/s; on the simulator a box beside the path is passed faster
than 0.1 m/s but below the bound, and a box that comes onto the path after an off-path sighting is met
at 0.1 m/s or less, or not at all (the simulator's trace, not the executive's belief).
"""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import pytest

from create_vc.executive import ReferencePath
from create_vc.executive.controller import Command, LoopState, StepResult
from create_vc.executive.early_warning import (
    EarlyWarning,
    WarningConfig,
    _path_in_view,
    contact_speed_mps,
    off_path_bound_mps,
    off_path_cap_mps,
)
from create_vc.mission import load_mission
from create_vc.plan_file import plan_file_of
from create_vc.planner import plan_mission
from create_vc.safety import SafetyModel
from firmware_protocol.robot_spec import robot_spec
from tests.executive.test_executive_replan import corridor, drive

STEP = robot_spec("create2").speed_step_mps
R = 0.17  # the corridor mission's radius


def simulated_contact_speed(v0: float, distance_m: float, accel: float, delay_s: float) -> float:
    """Drive ``delay_s`` at v0, then lose ``accel``·dt per 0.1 ms step, until ``distance_m`` is covered
    (the speed then) or the robot stands (0)."""
    dt = 1e-4
    x, v, t = 0.0, v0, 0.0
    while v > 0.0:
        if t >= delay_s:
            v = max(0.0, v - accel * dt)
        x += v * dt
        t += dt
        if x >= distance_m:
            return v
    return 0.0


def simulated_bound(cfg: WarningConfig, accel: float) -> float:
    """The largest v0 whose simulated contact speed at the bit range is the warning speed (bisection)."""
    lo, hi = cfg.warn_speed_mps, 2.0
    for _ in range(40):
        mid = (lo + hi) / 2.0
        if simulated_contact_speed(mid, cfg.bit_range_m, accel, cfg.reaction_s) <= cfg.warn_speed_mps:
            lo = mid
        else:
            hi = mid
    return lo


def test_the_cap_is_the_stop_bound_at_the_bit_range_less_half_a_step() -> None:
    cfg = WarningConfig()
    accel = robot_spec("create2").wheel_accel_mps2
    bound = simulated_bound(cfg, accel)
    assert off_path_bound_mps("create2", cfg) == pytest.approx(bound, abs=2e-3)
    assert 0.40 < bound < 0.42  # the docstring's "0.41 m/s" from the bits alone
    cap = off_path_cap_mps("create2", cfg)
    # The command rounded half a step up (the dither's band) still meets the box at <= 0.1 m/s.
    assert cap + STEP / 2.0 <= bound + 2e-3
    assert simulated_contact_speed(cap + STEP / 2.0, cfg.bit_range_m, accel, cfg.reaction_s) <= 0.1 + 2e-3
    assert cap > cfg.warn_speed_mps + 2 * STEP
    # A farther bit range or a softer motor changes it the same way as the simulated stop.
    far = WarningConfig(bit_range_m=0.15)
    assert off_path_bound_mps("create2", far) == pytest.approx(simulated_bound(far, accel), abs=2e-3)
    for v0, d in ((0.5, 0.15), (0.3, 0.05), (0.2, 0.3)):
        assert contact_speed_mps(v0, d, accel, 0.045) == pytest.approx(
            simulated_contact_speed(v0, d, accel, 0.045), abs=2e-3
        )
    # Create 1 (no sensor ahead) and the switch keep the warning speed.
    assert off_path_cap_mps("create1", cfg) == cfg.warn_speed_mps
    assert off_path_cap_mps("create2", WarningConfig(off_path_cap=False)) == cfg.warn_speed_mps


class Stepper:
    """The corridor plan's early warning fed loop steps at 0.5 m/s, each 0.01 m further along."""

    def __init__(self, tmp_path: Path, model: str = "create2") -> None:
        mission = load_mission(corridor(tmp_path, model))
        self.ref = ReferencePath.from_plan(plan_file_of(plan_mission(mission), "corridor"))
        self.warning = EarlyWarning.for_mission(mission, model)
        self.s = 1.0

    def step(
        self, values: dict[int, int], phase: str = "track", safety: SafetyModel | None = None
    ) -> StepResult:
        self.s += 0.01
        x, y, heading, _ = self.ref.at(self.s)
        state = LoopState(phase=phase, s_m=self.s, speed_mps=0.5, sent_mps=0.5, travelled_m=self.s)
        result = StepResult(state, Command("drive", 0.5), {"t": self.s, "v_cmd": 0.5})
        ctx = SimpleNamespace(ref=self.ref, limits=SimpleNamespace(model=safety or SafetyModel(0.3)))
        return self.warning.apply(values, (x, y, heading), result, ctx)


NONE = {45: 0, 46: 0, 47: 0, 48: 0, 49: 0, 50: 0, 51: 0}
# front right's signal alone: its far end, (0.17 + 0.16)·sin 38° = 0.20 m off the path, is beside it.
BESIDE = {**NONE, 50: 300}
# center left's signal alone: its far end, 0.33·sin 13° = 0.07 m off the path, may be on the way.
AHEAD = {**NONE, 48: 300}


def independent_cap() -> float:
    return simulated_bound(WarningConfig(), robot_spec("create2").wheel_accel_mps2) - STEP / 2.0


def test_a_sighting_beside_the_path_caps_higher_and_one_that_may_be_ahead_at_0_1(tmp_path: Path) -> None:
    beside = Stepper(tmp_path).step(BESIDE)
    assert beside.fault is None and beside.command.speed_mps == pytest.approx(independent_cap(), abs=2e-3)
    ahead = Stepper(tmp_path).step(AHEAD)
    assert ahead.fault is None and ahead.command.speed_mps == pytest.approx(0.1)
    # The bits not streamed (only the signals): no bit can stop the robot.
    signals_only = {k: v for k, v in BESIDE.items() if k != 45}
    assert Stepper(tmp_path).step(signals_only).command.speed_mps == pytest.approx(0.1)
    # A localization margin that grows faster than the corridor test tolerates: the front bumps' likely
    # points sit 0.19 − 0.22·sin 38° = 5.5 cm inside the corridor's edge, the distance ahead is hold_m
    # plus the stop from the cap (0.15 + 0.40²/2 + 0.40·0.045 = 0.25 m): 0.20 m/m grows 5 cm, 0.25 m/m 6 cm.
    # A large but constant margin does not matter: the sighting and the robot share the error.
    def with_growth(per_m: float) -> float:
        safety = SafetyModel(0.3, margin_base_m=0.2, margin_per_m=per_m)
        return Stepper(tmp_path).step(BESIDE, safety=safety).command.speed_mps

    assert with_growth(0.25) == pytest.approx(0.1)
    assert with_growth(0.20) == pytest.approx(independent_cap(), abs=2e-3)


def test_the_caps_hold_hold_m_and_a_slow_hold_outlasts_a_later_fast_one(tmp_path: Path) -> None:
    hold = WarningConfig().hold_m
    run = Stepper(tmp_path)
    run.step(AHEAD)  # 0.1 m/s until travelled_m + hold
    slow_end = run.s + hold
    speeds = []
    last_beside = run.s
    while run.s < slow_end + hold + 0.05:
        values = BESIDE if run.s < slow_end - 0.05 else NONE
        speed = run.step(values).command.speed_mps
        speeds.append((run.s, speed))  # at the step's progress
        if values is BESIDE:
            last_beside = run.s
    seen = {"slow": 0, "fast": 0, "free": 0}
    for s, v in speeds:
        if s <= slow_end - 1e-9:
            assert v == pytest.approx(0.1), s
            seen["slow"] += 1
        elif s <= last_beside + hold - 0.02:
            assert v == pytest.approx(independent_cap(), abs=2e-3), s
            seen["fast"] += 1
        elif s > last_beside + hold + 0.01:
            assert v == 0.5, s  # the hold is over: the command as the controller made it
            seen["free"] += 1
    assert min(seen.values()) >= 3, seen


def test_a_sighting_while_turning_holds_0_1_into_the_track_phase(tmp_path: Path) -> None:
    run = Stepper(tmp_path)
    turning = run.step(BESIDE, phase="turn")
    assert turning.command.speed_mps == 0.5  # no cap outside 'track' (the turn's own speeds)
    assert run.step(NONE).command.speed_mps == pytest.approx(0.1)


def test_create1_keeps_0_1_for_its_wall_sensor_beside_the_path(tmp_path: Path) -> None:
    # The wall sensor's signal alone (packet 27, bit 8 clear): its far end, 0.16 m out to the right of
    # the rim's front right, lies beside the path (its bit's likely point, 0.185 m off, would stop it).
    result = Stepper(tmp_path, "create1").step({8: 0, 27: 300})
    assert result.fault is None and result.command.speed_mps == pytest.approx(0.1)


def test_a_path_turning_out_of_the_light_bumps_view_is_not_in_view() -> None:
    class Polyline:
        """A reference made of straight pieces (x, y) with at(s) and length_m, as ReferencePath."""

        def __init__(self, points: list[tuple[float, float]]) -> None:
            self.points = points
            self.lengths = [math.dist(a, b) for a, b in zip(points, points[1:], strict=False)]
            self.length_m = sum(self.lengths)

        def at(self, s: float) -> tuple[float, float, float, float]:
            pieces = zip(self.points, self.points[1:], strict=False)
            for (a, b), length in zip(pieces, self.lengths, strict=True):
                if s <= length:
                    f = s / length
                    heading = math.atan2(b[1] - a[1], b[0] - a[0])
                    return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), heading, 0.0
                s -= length
            return (*self.points[-1], 0.0, 0.0)

    fan = math.radians(75.0)
    pose = (0.0, 0.0, 0.0)
    assert _path_in_view(Polyline([(0, 0), (1, 0)]), 0.0, 0.3, pose, R, fan)
    # A right turn 0.05 m ahead: 0.2 m down the new leg the path is 76° right of the heading.
    assert not _path_in_view(Polyline([(0, 0), (0.05, 0), (0.05, -1)]), 0.0, 0.3, pose, R, fan)
    # A gentle one stays in view.
    assert _path_in_view(Polyline([(0, 0), (0.1, 0), (1.1, -0.5)]), 0.0, 0.3, pose, R, fan)


def test_a_box_beside_the_path_is_passed_faster_than_0_1_but_below_the_bound(tmp_path: Path) -> None:
    side = (1.6, 1.2 - R - 0.04 - 0.3, 2.4, 1.2 - R - 0.04)  # 4 cm of floor beside the robot's side
    run = drive(corridor(tmp_path, "create2"), "create2", replan=False, boxes=(side,))
    assert run.result.exit_code == 0, run.result.message()
    assert run.contact_speeds() == []
    warnings = [e for e in run.events if e.get("event") == "early_warning"]
    assert warnings and not any(e["on_path"] for e in warnings)
    trace = run.sim.trace  # type: ignore[attr-defined]
    beside = [r.speed_mps for r in trace if side[0] + 0.1 <= r.x_m <= side[2] - 0.1]
    bound = simulated_bound(WarningConfig(), robot_spec("create2").wheel_accel_mps2)
    assert beside and 0.1 + STEP < max(beside) <= bound + 1e-3
    assert min(beside) > 0.1 + STEP  # no crawl beside it


@pytest.mark.parametrize("intrusion_m", [0.02, 0.17])
def test_a_box_met_on_the_path_after_an_offpath_sighting_is_not_hit_fast(
    tmp_path: Path, intrusion_m: float
) -> None:
    # Beside the path (2 cm of floor), then a box whose edge reaches ``intrusion_m`` into the robot's
    # corridor 5 cm after the first one ends: the robot comes to it at the off-path cap.
    side = (1.2, 1.2 - R - 0.02 - 0.3, 2.2, 1.2 - R - 0.02)
    top = 1.2 - R + intrusion_m
    block = (2.25, top - 0.3, 2.55, top)
    run = drive(corridor(tmp_path, "create2"), "create2", replan=False, boxes=(side, block))
    trace = run.sim.trace  # type: ignore[attr-defined]
    approach = [r.speed_mps for r in trace if 1.9 <= r.x_m <= 2.0]
    assert approach and min(approach) > 0.1 + STEP  # it was faster than the old cap
    assert all(v <= 0.1 for v in run.contact_speeds())
    assert run.result.exit_code == 1 and run.result.stop_code == "obstacle", run.result.message()
    truth = run.sim.truth  # type: ignore[attr-defined]
    assert truth.x_m + R < block[0] + 0.01  # stopped before the box's face (1 cm: the rim near its corner)
