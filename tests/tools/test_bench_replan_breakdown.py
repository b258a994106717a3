"""tools/bench_replan.py's time breakdown: its parts add up to the run's time beyond the informed plan.

A synthetic log (no simulation): a first leg driven 1 m along a straight 3 m plan and stopped, a
recovery gap, then a second leg driven to its end; the parts are checked against figures computed here
from the reference paths' own plan times.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from create_vc.executive import ReferencePath
from create_vc.mission import Mission, Pose, Robot, World
from create_vc.plan_file import plan_file_of
from create_vc.planner import plan_mission
from tools.bench_replan import _Events, breakdown


def _ref(start_x: float) -> ReferencePath:
    robot = Robot("create2", accel_mps2=0.3, decel_mps2=0.3)
    mission = Mission(
        robot,
        World(((0.0, 0.0), (5.0, 0.0), (5.0, 2.0), (0.0, 2.0)), ()),
        Pose(start_x, 1.0, 0.0),
        Pose(4.0, 1.0),
        "line",
    )
    return ReferencePath.from_plan(replace(plan_file_of(plan_mission(mission), "line"), mission=mission))


def test_the_parts_add_up_to_the_time_beyond_the_informed_plan() -> None:
    first, second = _ref(0.5), _ref(1.4)
    log = _Events(first)
    log.legs.append(second)
    # Leg 1: 6 s of steps, the last at s = 1 m; a stop, then the re-plan at t = 7 s, back-off of 0.05 m.
    log.steps += [(0.5 * i, "track", min(0.2 * i, 1.0)) for i in range(13)]
    log.events += [{"event": "replan", "t": 7.0, "plan_time": second.travel_time_s}]
    log.events += [{"event": "back_off", "t": 8.0, "distance": 0.05}]
    # Leg 2 from t = 8.5 s: 1 s turning in place, then tracking to its end, 12 s in all.
    log.steps += [(8.5 + 0.5 * i, "align" if i < 2 else "track", 0.0) for i in range(3)]
    log.steps += [(8.5 + 0.5 * i, "track", second.length_m) for i in range(3, 25)]
    informed_s = 10.0
    b = breakdown(log, informed_s)
    total = log.steps[-1][0] - log.steps[0][0]
    assert b.tracking_s + b.recovery_s + b.route_s == pytest.approx(total - informed_s)
    assert b.recovery_s == pytest.approx(8.5 - 6.0)
    assert b.route_s == pytest.approx(first.plan_time_at(1.0) + second.travel_time_s - informed_s)
    assert b.start_turns_s == pytest.approx(1.0) and b.back_off_m == pytest.approx(0.05)
