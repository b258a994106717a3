"""tools/bench_replan.py's oracle: where the path first comes within sensor reach, and the bound's sum.

A straight 3.5 m plan in an empty 5 m × 2 m room with one box across it. Where the sensors first reach
the box is computed here from the sensors' layout (firmware_protocol/proximity.py) and the simulator's
reach (sim/proximity.py) by plane geometry, not by the bench's ray casting.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from create_vc.executive import ReferencePath
from create_vc.mission import Mission, Pose, Robot, World
from create_vc.plan_file import plan_file_of
from create_vc.planner import plan_mission
from create_vc.sim.proximity import LIGHT_REACH_M
from create_vc.sim.world import box_polygon
from firmware_protocol.proximity import LIGHT_BUMPS
from firmware_protocol.robot_spec import robot_spec
from tools.bench_replan import oracle, sensing_span, sequential_oracle

ROOM = ((0.0, 0.0), (5.0, 0.0), (5.0, 2.0), (0.0, 2.0))
#: A box whose near face is at x = 2.5 m, across the path y = 1.
BOX = (2.5, 0.8, 2.8, 1.2)


def _mission(model: str, obstacles: tuple[tuple[tuple[float, float], ...], ...] = ()) -> Mission:
    robot = Robot(model, accel_mps2=0.3, decel_mps2=0.3)  # type: ignore[arg-type]
    return Mission(robot, World(ROOM, obstacles), Pose(0.5, 1.0, 0.0), Pose(4.0, 1.0), "line")


def _plan(mission: Mission):  # type: ignore[no-untyped-def]
    return replace(plan_file_of(plan_mission(mission), "line"), mission=mission)


def test_light_bumps_first_reach_a_box_ahead_where_the_nearest_ray_is_at_full_reach() -> None:
    mission = _mission("create2")
    ref = ReferencePath.from_plan(_plan(mission))
    r = mission.robot.radius_m
    # Each sensor sits on the rim at bearing b and casts rays at b and b ± its half width; a ray at angle
    # a from the rim point reaches the face x = 2.5 when the centre is (r·cos b + reach·cos a) short of it.
    ahead = max(
        r * math.cos(s.rim_bearing_rad) + LIGHT_REACH_M * math.cos(a)
        for s in LIGHT_BUMPS
        for a in (
            s.look_bearing_rad - s.half_width_rad,
            s.look_bearing_rad,
            s.look_bearing_rad + s.half_width_rad,
        )
        if abs(r * math.sin(s.rim_bearing_rad) + LIGHT_REACH_M * math.sin(a))
        < 0.2  # the ray's end is on the face
    )
    span = sensing_span(ref, "create2", r, [BOX])
    assert span is not None
    assert span[0] == pytest.approx(BOX[0] - ahead - 0.5, abs=0.011)
    assert span[1] == pytest.approx(BOX[0] - r - 0.5, abs=0.011)


def test_create1_senses_a_box_ahead_only_at_contact_and_a_box_off_the_route_not_at_all() -> None:
    mission = _mission("create1")
    ref = ReferencePath.from_plan(_plan(mission))
    r = mission.robot.radius_m
    sense, contact = sensing_span(ref, "create1", r, [BOX]) or (None, None)
    assert sense == contact == pytest.approx(BOX[0] - r - 0.5, abs=0.011)
    assert sensing_span(ref, "create1", r, [(2.0, 1.7, 2.2, 1.9)]) is None  # 0.53 m left of the path


def test_the_oracle_is_the_first_plan_to_its_stop_plus_a_plan_from_there_knowing_the_box() -> None:
    mission = _mission("create2")
    plan = _plan(mission)
    ref = ReferencePath.from_plan(plan)
    informed_mission = _mission("create2", (box_polygon(BOX),))
    bound = oracle(mission, plan, informed_mission, [BOX])
    assert math.isfinite(bound.time_s)
    assert bound.sense_s_m <= bound.stop_s_m <= bound.contact_s_m
    # Recompute the second leg here: at rest, backed straight off the path's pose, under the first plan's
    # model with its margin carried on from the distance driven and Create 2's speed-step reserve.
    x, y, heading, _ = ref.at(bound.stop_s_m)
    base = plan.safety
    assert base is not None
    safety = replace(
        base,
        margin_base_m=base.margin_base_m + base.margin_per_m * (bound.stop_s_m + bound.back_off_m),
        speed_reserve_mps=max(base.speed_reserve_mps, robot_spec("create2").speed_step_mps / 2.0),
    )
    start = Pose(x - bound.back_off_m, y, round(math.degrees(heading)) * math.pi / 180.0)
    leg = plan_mission(replace(informed_mission, start=start), safety=safety)
    assert bound.time_s == pytest.approx(
        ref.plan_time_at(bound.stop_s_m) + leg.trajectory.travel_time_s, abs=0.05
    )
    # The informed plan knew the box from the start: its route round the box is no slower than a stop.
    assert _plan(informed_mission).samples[-1][0] <= bound.time_s + 1e-6


def test_a_box_beyond_every_sensor_bounds_the_run_by_the_first_plan_itself() -> None:
    mission = _mission("create2")
    plan = _plan(mission)
    far = (2.0, 1.75, 2.2, 1.95)  # the path passes 0.58 m from its nearest edge
    bound = oracle(mission, plan, _mission("create2", (box_polygon(far),)), [far])
    assert bound.time_s == pytest.approx(ReferencePath.from_plan(plan).travel_time_s)


def test_the_sequential_estimate_with_one_box_is_the_oracle_over_the_same_stop_points() -> None:
    mission = _mission("create2")
    plan = _plan(mission)
    informed_mission = _mission("create2", (box_polygon(BOX),))
    bound = oracle(mission, plan, informed_mission, [BOX], stops=2)  # 2 stop points: 8 plans each
    one_by_one = sequential_oracle(mission, plan, [BOX], stops=2)
    assert one_by_one.time_s == pytest.approx(bound.time_s, abs=1e-9)
    assert one_by_one.stop_s_m == pytest.approx(bound.stop_s_m)


def test_the_sequential_estimate_stops_again_for_a_box_it_did_not_know_and_no_sooner() -> None:
    mission = _mission("create1")
    plan = _plan(mission)
    far = (3.3, 0.8, 3.5, 1.2)  # behind BOX on the straight path: a Create 1 meets it only on the next leg
    both = sequential_oracle(mission, plan, [BOX, far], stops=1, back_offs=(0.1,))
    first = sequential_oracle(mission, plan, [BOX], stops=1, back_offs=(0.1,))
    # The first stop is at the first box's contact either way; the second box costs a second stop.
    assert (
        both.sense_s_m
        == pytest.approx(first.sense_s_m)
        == pytest.approx(BOX[0] - mission.robot.radius_m - 0.5, abs=0.011)
    )
    assert first.back_off_m == pytest.approx(0.1)  # one stop
    assert both.back_off_m == pytest.approx(0.2)  # two: the detour round BOX meets the second box
    assert math.isfinite(both.time_s) and both.time_s > first.time_s + 1.0


def test_the_sequential_estimate_stops_by_the_first_contact_with_any_box_not_the_first_seen() -> None:
    # A wall-like box beside the route, 8 cm off the robot's rim, is sensed first (a side light bump at
    # s = 0.33 m) but never touched; BOX across the route is touched first. The stops must come before
    # that contact, not run on to the goal (where the side box's "contact" lies) through BOX.
    mission = _mission("create2")
    plan = _plan(mission)
    side = (1.2, 1.0 + mission.robot.radius_m + 0.08, 3.2, 1.45)
    bound = sequential_oracle(mission, plan, [side, BOX], stops=2, back_offs=(0.1,))
    assert bound.sense_s_m < 1.0  # the side box was sensed first
    assert bound.contact_s_m == pytest.approx(BOX[0] - mission.robot.radius_m - 0.5, abs=0.011)
    # A robot that learns the boxes on the way is no faster than the plan that knew both from the start.
    informed = _plan(_mission("create2", (box_polygon(side), box_polygon(BOX))))
    assert bound.time_s >= informed.samples[-1][0] - 1e-6
