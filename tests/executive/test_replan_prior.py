"""The size prior of re-planning (replan.prior_bump_shape, prior_sighting_shape, ReplanConfig.prior_size_m).

The geometry is checked against constructions made here (the pressed arc, squares touching it, the
cones), not against the functions' own steps; the end-to-end runs on the simulator are judged from its
ground truth (the box, the true final pose, the trace).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon, box
from shapely.ops import unary_union

from create_vc.executive.early_warning import Detection, EarlyWarning, Sighting
from create_vc.executive.replan import (
    HALF_DISC_SEGMENTS,
    PRIOR_BEARINGS,
    ReplanConfig,
    Replanner,
    bump_shape,
    prior_bump_shape,
    prior_sighting_shape,
    sighting_shape,
)
from create_vc.mission import load_mission
from tests.executive.test_executive_replan import drive
from tests.support.missions import robot_dict

R = 0.17  # the Create's radius
DETAILS = ("bump (left and right bumper)", "bump (left bumper)", "bump (right bumper)")
ROOT = Path(__file__).resolve().parents[2]


def pressed_span_deg(detail: str, config: ReplanConfig) -> tuple[float, float]:
    """The bearings the bumper may be pressed at, from ReplanConfig's spans (as the module doc says)."""
    if "left and right" in detail:
        return config.both_span_deg
    if "left" in detail:
        return config.side_span_deg
    return (-config.side_span_deg[1], -config.side_span_deg[0])


def rim_arc(pose: tuple[float, float, float], span_deg: tuple[float, float], n: int = 400) -> LineString:
    x, y, h = pose
    lo, hi = (math.radians(v) for v in span_deg)
    return LineString(
        [
            (x + R * math.cos(h + lo + (hi - lo) * i / n), y + R * math.sin(h + lo + (hi - lo) * i / n))
            for i in range(n + 1)
        ]
    )


def ahead(pose: tuple[float, float, float], forward_m: float) -> Polygon:
    """The half-plane ahead of the line across the heading ``forward_m`` in front of the pose (3 m deep)."""
    x, y, h = pose
    ux, uy = math.cos(h), math.sin(h)
    corners = [(forward_m, -3.0), (forward_m + 3.0, -3.0), (forward_m + 3.0, 3.0), (forward_m, 3.0)]
    return Polygon([(x + a * ux - b * uy, y + a * uy + b * ux) for a, b in corners])


poses = st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0), st.floats(-math.pi, math.pi))


@settings(max_examples=25, deadline=None)
@given(pose=poses, detail=st.sampled_from(DETAILS), size=st.floats(0.3, 1.0))
def test_the_bump_prior_holds_the_sector_as_felt_reaches_no_further_than_the_prior_and_spares_the_disc(
    pose: tuple[float, float, float], detail: str, size: float
) -> None:
    config = ReplanConfig(prior_size_m=size)
    prior = prior_bump_shape(pose, detail, R, config)
    felt = bump_shape(pose, detail, R, config)
    assert felt.difference(prior).area < 1e-9  # contains the shape as felt
    widened = prior.difference(felt)
    # Every point of the widening is within the prior of a point of the pressed arc (plus what the
    # polygons round up: the half-discs' circumscribed arcs and the spacing of the contact points).
    lo, hi = pressed_span_deg(detail, config)
    spacing = R * math.radians(hi - lo) / (PRIOR_BEARINGS - 1)
    reach = (size + spacing) / math.cos(math.pi / (2 * HALF_DISC_SEGMENTS))
    assert widened.difference(rim_arc(pose, (lo, hi)).buffer(reach + 1e-4, 64)).area < 1e-8
    assert widened.intersection(Point(pose[0], pose[1]).buffer(R - 1e-4, 64)).area < 1e-9  # not the disc
    assert prior.area > 2.0 * felt.area  # and it is wider than the sector as felt


@settings(max_examples=60, deadline=None)
@given(
    pose=poses,
    detail=st.sampled_from(DETAILS),
    where=st.floats(0.0, 1.0),
    side_share=st.floats(0.3, 1.0),
    tilt_deg=st.floats(-45.0, 45.0),
    corner=st.booleans(),
    along=st.floats(0.0, 1.0),
)
def test_a_square_of_the_prior_s_extent_pressing_the_bumper_lies_in_the_bump_prior(
    pose: tuple[float, float, float],
    detail: str,
    where: float,
    side_share: float,
    tilt_deg: float,
    corner: bool,
    along: float,
) -> None:
    """Any square of diagonal up to the prior, touching the rim in the pressed part from outside (by a
    corner, or by a side lying on the tangent there), lies in the prior's shape where it is ahead of the
    rearmost pressed point."""
    config = ReplanConfig()
    lo, hi = pressed_span_deg(detail, config)
    x, y, h = pose
    b = h + math.radians(lo + (hi - lo) * where)
    c = (x + R * math.cos(b), y + R * math.sin(b))
    side = side_share * config.prior_size_m / math.sqrt(2.0)
    if corner:  # a corner at c, its sides opening within ±45° of square to the normal
        d1, d2 = b + math.radians(45.0 + tilt_deg), b + math.radians(-45.0 + tilt_deg)
        o = c
    else:  # a side on the tangent at c, c a share ``along`` of the way along it
        d1, d2 = b + math.pi / 2.0, b
        o = (c[0] - along * side * math.cos(d1), c[1] - along * side * math.sin(d1))
    u1, u2 = (math.cos(d1), math.sin(d1)), (math.cos(d2), math.sin(d2))
    square = Polygon(
        [
            o,
            (o[0] + side * u1[0], o[1] + side * u1[1]),
            (o[0] + side * (u1[0] + u2[0]), o[1] + side * (u1[1] + u2[1])),
            (o[0] + side * u2[0], o[1] + side * u2[1]),
        ]
    )
    assert square.intersection(Point(x, y).buffer(R - 1e-6, 256)).area < 1e-9  # it only touches the disc
    rear = R * min(math.cos(math.radians(lo)), math.cos(math.radians(hi)))
    part = square.intersection(ahead(pose, rear))
    prior = prior_bump_shape(pose, detail, R, config)
    assert part.difference(prior).area < 1e-6  # (a sliver at the rim, between two contact points)
    # The shape as felt (0.2 m beyond the rim) leaves out much of the larger squares.
    if side > 0.3:
        assert part.difference(bump_shape(pose, detail, R, config)).area > 0.01


def _warning_with(cones: list[tuple[tuple[float, float], tuple[float, float], float]]) -> EarlyWarning:
    """An early warning whose last detection holds one sighting per (near, axis end, half-angle)."""
    mission = load_mission(ROOT / "missions" / "paper_experiment.yaml")
    warning = EarlyWarning.for_mission(mission, "create2")
    sightings = []
    for near, far, half in cones:
        axis = math.atan2(far[1] - near[1], far[0] - near[0])
        reach = math.hypot(far[0] - near[0], far[1] - near[1])
        edge = [
            (near[0] + reach * math.cos(axis + a), near[1] + reach * math.sin(axis + a))
            for a in (-half, 0.0, half)
        ]
        sightings.append(Sighting("center", 300, False, near, far, (near, *edge)))
    warning.last = Detection(1.0, (1.0, 1.2, 0.0), tuple(sightings))
    return warning


@settings(max_examples=30, deadline=None)
@given(bearings=st.lists(st.floats(-70.0, 70.0), min_size=1, max_size=3), reach=st.floats(0.1, 0.3))
def test_the_sighting_prior_holds_the_cones_reaches_no_further_than_the_prior_and_spares_the_disc(
    bearings: list[float], reach: float
) -> None:
    cones = []
    for bearing in bearings:  # sensors on the rim of the robot at (1.0, 1.2) heading 0, looking out
        a = math.radians(bearing)
        near = (1.0 + R * math.cos(a), 1.2 + R * math.sin(a))
        cones.append(
            (near, (near[0] + reach * math.cos(a), near[1] + reach * math.sin(a)), math.radians(10.0))
        )
    warning = _warning_with(cones)
    config = ReplanConfig()
    prior = prior_sighting_shape(warning, config)
    seen = sighting_shape(warning, config.depth_m)
    assert prior is not None and seen is not None
    assert seen.difference(prior).area < 1e-9
    widened = prior.difference(seen)
    # (of their hull: the shapes of several sightings are one convex hull, as the cones as seen are)
    all_cones = unary_union([Polygon(s.cone) for s in warning.last.sightings]).convex_hull  # type: ignore[union-attr]
    grown = config.prior_size_m / math.cos(math.pi / (2 * HALF_DISC_SEGMENTS))
    assert widened.difference(all_cones.buffer(grown + 1e-4, 64)).area < 1e-8
    assert widened.intersection(Point(1.0, 1.2).buffer(R - 1e-4, 64)).area < 1e-9
    assert prior.area > seen.area + 0.05


#: A cut-out of tools/bench_replan.py's room-3 (tools/bench_plan.random_mission(16, seed=3)) around its
#: one-box run's box, which the Create 1 meets at its corner with the right of its bumper.
ROOM3_OBSTACLES = [
    [
        [2.4583, 2.5919],
        [2.3247, 2.6124],
        [2.1543, 2.478],
        [2.1717, 2.275],
        [2.3264, 2.1739],
        [2.5214, 2.2417],
        [2.5763, 2.4402],
    ],
    [[1.1153, 2.1683], [1.4791, 2.2968], [1.0147, 2.4669]],
]
ROOM3_BOX = (0.8209, 2.9166, 1.1026, 3.1983)


def _mission_file(
    tmp_path: Path, name: str, world: dict, start: tuple[float, float, float], goal: tuple[float, float]
) -> Path:
    mission = {
        "name": name,
        "robot": robot_dict("create1"),
        "world": world,
        "start": {"x": start[0], "y": start[1], "heading": start[2]},
        "goal": {"x": goal[0], "y": goal[1]},
    }
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(mission))
    return path


def test_a_box_met_at_its_corner_costs_one_replan_with_the_prior_and_more_without(tmp_path: Path) -> None:
    world = {"boundary": [[0, 0], [3.6, 0], [3.6, 3.6], [0, 3.6]], "obstacles": ROOM3_OBSTACLES}
    path = _mission_file(tmp_path, "room3-cut", world, (0.522, 2.581, 79.0), (1.75, 2.97))
    truth = box(*ROOM3_BOX)
    size = ReplanConfig().prior_size_m
    # With the prior: one re-plan, and the goal.
    run = drive(path, "create1", replan=True, boxes=(ROOM3_BOX,), config=ReplanConfig(prior_size_m=size))
    assert run.result.exit_code == 0 and run.goal_error() < 0.05, run.result.message()
    assert run.worst_known_braking_violation() <= 0.01
    events = [e for e in run.events if e.get("event") == "replan"]
    assert len(events) == 1 and events[0]["shape"] == "prior"
    # The one shape covers the whole box (as odometry placed it, within 1 cm): the detour does not meet
    # it again.
    shape = unary_union([Polygon(o) for o in events[0]["obstacles"]])
    assert truth.difference(shape.buffer(0.01)).area < 0.01 * truth.area
    # Without it, one re-plan allowed (the rest of the run, 2-3 more, is not needed to make the point):
    # the shape as felt covers a corner of the box only, and the detour meets the same box again.
    without = drive(
        path, "create1", replan=True, boxes=(ROOM3_BOX,), config=ReplanConfig(prior_size_m=0.0, max_replans=1)
    )
    events = [e for e in without.events if e.get("event") == "replan"]
    assert len(events) == 1 and events[0]["shape"] == "seen"
    felt = unary_union([Polygon(o) for o in events[0]["obstacles"]])
    assert felt.intersects(truth) and truth.difference(felt).area > 0.3 * truth.area
    assert without.result.exit_code == 1 and "no re-plan left" in without.result.reason
    end = without.sim.truth
    assert truth.distance(Point(end.x_m, end.y_m)) < R + 0.05  # stopped again at the same box
    # (Over 4 starts within 1 cm and 1 degree of this one, run to the goal: 1 re-plan with the prior,
    # 3 or 4 without.)


def test_where_the_prior_closes_the_only_way_the_shape_as_felt_is_planned_on(tmp_path: Path) -> None:
    # A hall 1 m wide, a box from the wall to 5 cm short of the route: 0.55 m of floor beside it, room
    # for the robot, but a prior half a metre to each side of where it was felt reaches the other wall.
    width = 1.0
    world = {"boundary": [[0, 0], [3.0, 0], [3.0, width], [0, width]]}
    path = _mission_file(tmp_path, "hall", world, (0.4, width / 2, 0.0), (2.6, width / 2))
    hall_box = (1.3, 0.0, 1.55, width / 2 - 0.05)
    run = drive(path, "create1", replan=True, boxes=(hall_box,))
    assert run.result.exit_code == 0 and run.goal_error() < 0.05, run.result.message()
    assert run.worst_known_braking_violation() <= 0.01
    events = [e for e in run.events if e.get("event") == "replan"]
    assert (
        len(events) == 1
        and events[0]["shape"] == "seen"
        and "cannot be reached" in events[0]["prior_refused"]
    )
    # The prior's shape at that stop, with the robot's disc grown round it, cuts the hall in two.
    pose = tuple(events[0]["pose"])
    prior = prior_bump_shape(pose, events[0]["seen"]["detail"], R, ReplanConfig())  # type: ignore[arg-type]
    free = box(0.0, 0.0, 3.0, width).difference(prior.buffer(R))
    parts = getattr(free, "geoms", [free])
    start_side = [p for p in parts if p.contains(Point(0.4, width / 2))]
    assert start_side and not start_side[0].contains(Point(2.6, width / 2))


#: An empty 4 m x 2.4 m room (the Replanner tests' world).
OPEN_ROOM = {"boundary": [[0, 0], [4.0, 0], [4.0, 2.4], [0, 2.4]]}


def _open_room_replanner(tmp_path: Path) -> Replanner:
    """A Replanner for a straight mission across OPEN_ROOM."""
    from dataclasses import replace

    from create_vc.plan_file import plan_file_of
    from create_vc.planner import plan_mission

    mission = load_mission(_mission_file(tmp_path, "open", OPEN_ROOM, (0.4, 1.2, 0.0), (3.6, 1.2)))
    replanner = Replanner(mission, replace(plan_file_of(plan_mission(mission), "open"), mission=mission))
    return replanner


def test_prior_shapes_merge_with_shapes_added_before_where_their_hull_keeps_off_the_robot(
    tmp_path: Path,
) -> None:
    replanner = _open_room_replanner(tmp_path)
    earlier = box(1.9, 1.0, 2.1, 1.4)  # a shape 3 cm beyond where the prior of a bump below reaches
    replanner._add(earlier, 0.04)
    frontal = (1.9 - 0.03 - 0.5 - R - 0.01, 1.2, 0.0)  # head on, the prior's far edge 3-4 cm short of it
    prior = prior_bump_shape(frontal, DETAILS[0], R, replanner.config)
    assert 0.0 < prior.distance(earlier) <= replanner.config.merge_gap_m
    hull, absorbed, credit = replanner._merge(prior, frontal)
    assert absorbed == [0] and credit == pytest.approx(0.04)
    assert hull.buffer(1e-9).contains(prior) and hull.buffer(1e-9).contains(earlier)
    assert hull.intersection(Point(frontal[0], frontal[1]).buffer(R - 0.03, 64)).is_empty
    # A side bump's prior wraps round the bumper: its hull would reach into the robot, so it is kept apart.
    side = (frontal[0] + 0.03, frontal[1] - 0.1, 0.3)
    side_prior = prior_bump_shape(side, DETAILS[1], R, replanner.config)
    assert side_prior.distance(earlier) <= replanner.config.merge_gap_m
    assert side_prior.convex_hull.intersection(Point(side[0], side[1]).buffer(R - 0.03, 64)).area > 1e-3
    assert replanner._merge(side_prior, side) == (side_prior, [], math.inf)


def test_the_prior_is_backed_off_from_only_where_the_back_off_leaves_the_new_start_room(
    tmp_path: Path,
) -> None:
    from create_vc.executive.monitor import StopReason

    replanner = _open_room_replanner(tmp_path)
    pose, bump = (2.0, 1.2, 0.0), StopReason("bump", DETAILS[0])
    felt = bump_shape(pose, DETAILS[0], R, replanner.config)
    least = replanner.config.back_off_m
    kind, refused, retreat = replanner._prior_or_seen(bump, pose, 0.0, felt, 0.04, least)
    assert kind == "prior" and refused is None and retreat.freed.area > 3.0 * felt.area
    # The back-off planned with it: to where the start has the margin plus start_clearance_m of room.
    assert least <= retreat.distance_m <= retreat.room_m
    # A box 5 cm behind the robot's rim: backing off stops 2 cm short of it (rear_clearance_m), where the
    # new start has not the margin plus start_clearance_m (9 cm) of room: the shape as felt.
    behind = [(1.6, 1.0), (1.78, 1.0), (1.78, 1.4), (1.6, 1.4)]
    boxed = load_mission(
        _mission_file(
            tmp_path,
            "boxed",
            {**OPEN_ROOM, "obstacles": [[list(p) for p in behind]]},
            (0.4, 1.2, 0.0),
            (3.6, 1.2),
        )
    )
    replanner.mission = boxed
    kind, refused, retreat = replanner._prior_or_seen(bump, pose, 0.0, felt, 0.04, least)
    assert kind == "seen" and "no start room" in str(refused)
    # The back-off is then the felt shape's (the robot's disc, grown 1 cm, cut out of it).
    assert retreat.freed.within(felt.buffer(1e-9)) and retreat.freed.area > 0.9 * felt.area
    replanner.config = ReplanConfig(prior_size_m=0.0)  # the prior off: always the shape as felt
    kind, refused, retreat = replanner._prior_or_seen(bump, pose, 0.0, felt, 0.04, least)
    assert (kind, refused) == ("seen", None) and retreat.freed.within(felt.buffer(1e-9))
