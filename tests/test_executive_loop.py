"""The pure controller step driven by a kinematic unicycle: tracks, respects limits, stops at the goal."""

from __future__ import annotations

import math

import pytest
from test_executive_plans import l_plan

from create_vc.executive.controller import Command, LoopContext, step
from create_vc.executive.governor import SpeedLimits
from create_vc.executive.reference import ReferencePath, wrap_angle
from create_vc.executive.tracking import TrackingGains

DT = 0.015
HALF_TRACK = 0.1175


def _simulate(ref: ReferencePath, pose, limits: SpeedLimits, gains: TrackingGains, clearance=lambda x, y: 10.0,
              curvature_bias: float = 0.0, max_steps: int = 20000):
    """Run the controller on a perfect unicycle; the actual curvature is the command plus a bias."""
    ctx = LoopContext(ref, limits, gains, clearance)
    state = ctx.initial_state(0.0)
    x, y, h = pose
    t = 0.0
    history = []
    for _ in range(max_steps):
        result = step(state, t, (x, y, h), DT, ctx)
        cmd: Command = result.command
        history.append((t, (x, y, h), result))
        assert result.fault is None, result.fault
        if cmd.kind == "drive":
            v, kappa = cmd.speed_mps, cmd.curvature_per_m + curvature_bias
            w = v * kappa
        elif cmd.kind == "spin":
            v, w = 0.0, cmd.wheel_mps / HALF_TRACK
        else:
            v = w = 0.0
        # exact unicycle arc over one frame
        if abs(w) < 1e-12:
            x += v * DT * math.cos(h)
            y += v * DT * math.sin(h)
        else:
            x += v / w * (math.sin(h + w * DT) - math.sin(h))
            y -= v / w * (math.cos(h + w * DT) - math.cos(h))
        h = wrap_angle(h + w * DT)
        t += DT
        state = result.state
        if state.phase == "done":
            return history, (x, y, h)
    raise AssertionError("did not finish")


LIMITS = SpeedLimits(max_speed_mps=0.3, accel_mps2=0.1, decel_mps2=0.1)
GOAL = (1.5, 1.5)


@pytest.mark.parametrize("bias", [0.0, 0.05])
def test_tracks_the_l_path_and_stops_at_the_goal(bias: float) -> None:
    ref = ReferencePath.from_plan_dict(l_plan())
    history, final = _simulate(ref, (0.0, 0.02, 0.1), LIMITS, TrackingGains(), curvature_bias=bias)
    assert math.hypot(final[0] - GOAL[0], final[1] - GOAL[1]) < 0.006
    lateral = [abs(r.record["lateral_error"]) for _, _, r in history if r.record.get("phase") == "track"]
    assert max(lateral[len(lateral) // 3:]) < 0.01  # the start offset is gone after the first third


def test_speed_command_respects_accel_and_decel() -> None:
    ref = ReferencePath.from_plan_dict(l_plan())
    history, _ = _simulate(ref, (0.0, 0.0, 0.0), LIMITS, TrackingGains())
    speeds = [r.command.speed_mps for _, _, r in history if r.command.kind in ("drive", "stop")]
    steps = [b - a for a, b in zip(speeds, speeds[1:], strict=False)]
    assert max(steps) <= LIMITS.accel_mps2 * DT + 1e-12
    assert min(steps) >= -LIMITS.decel_mps2 * DT - 1e-12
    assert max(speeds) == pytest.approx(0.3, abs=1e-3)


def test_travel_time_close_to_plan() -> None:
    ref = ReferencePath.from_plan_dict(l_plan())
    history, _ = _simulate(ref, (0.0, 0.0, 0.0), LIMITS, TrackingGains())
    track_times = [t for t, _, r in history if r.record.get("phase") == "track"]
    duration = track_times[-1] - track_times[0]
    assert ref.travel_time_s < duration < ref.travel_time_s + 1.0


def test_start_turn_aligns_first() -> None:
    ref = ReferencePath.from_plan_dict(l_plan(turn_at_start=math.pi / 2))
    history, final = _simulate(ref, (0.0, 0.0, math.pi / 2), LIMITS, TrackingGains())
    phases = [r.record["phase"] for _, _, r in history]
    assert phases[0] == "align" and "track" in phases
    first_track = phases.index("track")
    assert abs(history[first_track][1][2]) < 0.012
    assert all(r.command.kind == "spin" or r.command.kind == "stop" for _, _, r in history[:first_track])
    # the spin wheel speed is rate limited too
    wheels = [r.command.wheel_mps for _, _, r in history[:first_track]]
    assert max(abs(b - a) for a, b in zip(wheels, wheels[1:], strict=False)) <= LIMITS.accel_mps2 * DT + 1e-12
    assert math.hypot(final[0] - GOAL[0], final[1] - GOAL[1]) < 0.006


def test_braking_monitor_slows_the_robot_near_an_obstacle() -> None:
    # A wall 0.25 m left of the first leg only for x in [0.4, 0.9]: clearance there is small.
    def clearance(x: float, y: float) -> float:
        return 0.05 if 0.4 <= x <= 0.9 and y < 0.2 else 10.0

    ref = ReferencePath.from_plan_dict(l_plan())
    history, _ = _simulate(ref, (0.0, 0.0, 0.0), LIMITS, TrackingGains(), clearance=clearance)
    from create_vc.braking import stoppable_speed
    v_lim = float(stoppable_speed(0.05, 0.1, LIMITS.reaction_time_s + LIMITS.monitor_latency_s))
    inside = [r.command.speed_mps for _, p, r in history if 0.4 <= p[0] <= 0.9 and p[1] < 0.2
              and r.command.kind == "drive"]
    assert inside and max(inside) <= v_lim + 1e-9


def test_open_loop_drifts_and_closed_loop_does_not() -> None:
    ref = ReferencePath.from_plan_dict(l_plan())
    _, closed = _simulate(ref, (0.0, 0.0, 0.0), LIMITS, TrackingGains(), curvature_bias=0.05)
    _, opened = _simulate(ref, (0.0, 0.0, 0.0), LIMITS, TrackingGains(enabled=False), curvature_bias=0.05)
    err_closed = math.hypot(closed[0] - GOAL[0], closed[1] - GOAL[1])
    err_open = math.hypot(opened[0] - GOAL[0], opened[1] - GOAL[1])
    assert err_open > 5 * err_closed
