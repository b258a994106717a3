"""Re-planning (``create-vc run --replan``): after a stop for an unmapped obstacle, back off, map it, re-plan.

When the loop stops for a bump or for the early warning's obstacle on the way (early_warning.py), and
re-plans are left, ``Replanner.recover``:

1. confirms the stop in a checksummed frame (driver/stop.py's confirm_stop); unconfirmed, the run ends;
2. adds a conservative shape for what was seen to the map: for light-bump sightings, the cones of the
   sensors that fired from the rim out to their assumed range, pushed ``depth_m`` further along each
   sensor's axis (the far side of a box is not seen), as one convex hull; for a bump, the ring sector
   of the bumper the switches say was pressed (both: ±30° around the heading, one: 10°–80° on its side),
   from the rim out to ``depth_m`` beyond it. A shape that touches or comes within ``merge_gap_m`` of
   one added before replaces it by the convex hull of both (the boxes are convex: ``Replanner._merge``),
   so a detour does not meet the rest of a box seen at one corner a second and third time. The robot's
   own disc, where it stood and where it backs off to, is cut out (it was there, so it is free), and the
   shape is clipped to the room. With the size prior (``prior_size_m``, on by default for bumps) the
   shape is first where a convex thing of up to that extent (a bag, a box, a chair's base left on the
   floor) touching the bumper there may lie on the far side (prior_bump_shape; ``prior_sightings``
   does the same for cones, prior_sighting_shape, off by default): a Create 1 has only its bumper
   ahead, and the sector as felt covers a corner of a box, so the detour met the rest of it again.
   It is used only if the straight back-off leaves the new start room beside it and the planner finds
   a way on it; otherwise the shape as felt is backed off from and planned on, as without the prior
   (``Replanner._prior_or_seen``, the planning loop in ``recover``). Safety is the same either way:
   each leg is certified on the map it is planned on, and the back-off only goes where the rear is
   known clear. Measured (tools/bench_replan.py --rooms 6 --breakdown, Create 1, 30 runs; the prior
   off → on, before the shorter back-off of step 3): goal 86.7 % → 93.3 %, re-plans per run 2.03 →
   1.30 (max 5 → 3), contacts 53 → 38 (fastest 0.50 → 0.41 m/s), time over the informed plan max
   3.13 → 2.58 but median 1.54 → 1.63 (1.62 and 2.56 with step 3's, results/bench_replan.txt): a
   thing of 0.5 m could lie along the bumper, so after a head-on bump the shape is about 1.2 m wide
   and closes passages the box leaves open (paper_experiment, 1 box: 1.26 → 2.04). Create 2 runs are
   unchanged (its light bumps stop it before contact). Tried and worse (with the sighting prior on):
   keeping the prior only while its plan is at most 10 s longer than the plan on the shape as felt
   (goal 90.0 %, median 1.68, re-plans 1.57); the prior only for a stop near a shape added before
   (90.0 %, 1.59, 1.90); the thing centred on the contact's normal (fewer re-plans saved, 24 runs).
   A smaller prior is no cure for the median: 0.35 m gave 93.3 %, median 1.71, re-plans 1.53;
3. backs straight off at ``back_off_speed_mps`` within the mission's accel and decel: at least
   ``back_off_m`` after a bump or ``sighting_back_off_m`` after a stop for a sighting (0.05 m each; the
   ramp down is rate-limited like the ramp up), further (up to ``back_off_max_m``) while the new start
   would lie within the localization margin m(s) (plus ``start_clearance_m``) of an obstacle on the map
   the new leg is planned on (the shapes eroded as below), and only as far as the known map and the
   shapes as seen leave the rear clear (the clearance never falls below ``rear_clearance_m`` while
   closing in). After a bump it also goes on until a checksummed frame shows the bumper released,
   creeping past the planned distance if need be but never past where the rear is clear (still pressed
   there, the run ends: a leg started against the obstacle would stop for it at once). Neither OI spec
   gives the bumper's travel; the simulator's switch opens within 1 mm. The old 0.10 m after a bump was
   more than the start clearance asks for in about one bump in three (tools/bench_replan.py, Create 1:
   the bump back-offs fell from 0.112 to 0.090 m on average, the recovery from 2.5 to 2.2 s a bump). It
   stops for a cliff, a wheel drop or a wrong mode (the bumper is still pressed at first, so bumps are
   ignored while backing). At the mission's 0.1 m/s² a back-off is accel-bound: 0.06 m takes about
   1.4 s, 0.25 m about 3.6 s (tools/bench_replan.py's time breakdown). Its length is mostly the start
   clearance's, which pays: on the bench, start_clearance_m 0.02 backed off less but lost more on the
   new legs (their routes and starts near the shape) than it saved, and 0.08 reached the goal less
   often (Create 1: 25 of 30 runs against 26; Create 2: 28 against 29) and took longer in sum over the
   runs both reached (+4 % and +1.5 %);
4. re-plans from the pose reached, at rest and with its heading, with the same planner and cost, on the
   known map plus every shape added so far, under the first plan's safety model with its margin m(s)
   carried on from the distance driven so far (``Replanner.safety``), which the monitor then enforces.
   A shape was measured from the odometry pose, so it shares that pose's error: the planner and the
   monitor get it eroded by the margin of the moment it was seen (``_eroded``), so against it only the
   drift since counts.

The new leg is certified like any plan (plan_mission certifies or raises): the braking rule holds
against the known obstacles and the added shapes. No way to the goal left (the planner finds none)
or ``max_replans`` used: the run stops with exit 1 and one line saying so. A cliff or a wheel drop is
never re-planned. Every re-plan is a ``replan`` event in the log: where, what was seen, the shape added
and which (``shape``: "prior" or "seen", and ``prior_refused``: why the prior's was not kept), the
back-off, the new plan's time and its path.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from shapely.geometry import MultiPolygon, Point, Polygon
from shapely.geometry.polygon import orient
from shapely.ops import polylabel, unary_union

from create_vc.driver.frames import SensorFrame
from create_vc.driver.odometry import Pose2D
from create_vc.driver.stop import confirm_stop
from create_vc.errors import CreateVcError
from create_vc.executive.early_warning import EarlyWarning, EventLog, KnownMap
from create_vc.executive.governor import SpeedLimits, rate_limited
from create_vc.executive.monitor import StopReason, frame_fault
from create_vc.executive.reference import ReferencePath
from create_vc.mission import Mission, Pose, World
from create_vc.plan_file import PlanFile
from create_vc.safety import SafetyModel
from firmware_protocol import Model
from firmware_protocol.robot_spec import robot_spec

XY = tuple[float, float]
#: The stops a re-plan answers: a bump, and the early warning's obstacle on the way.
REPLANNABLE = ("bump", "obstacle")
#: Half the width of the core an eroded shape keeps (see _eroded).
CORE_HALF_WIDTH_M = 0.02
#: A merged shape's hull may reach this far into the robot's disc where it stopped (see Replanner._merge).
MERGE_RIM_DEPTH_M = 0.03
#: A stop that is this long after the last light-bump sighting does not use it for the shape (s).
SIGHTING_MAX_AGE_S = 1.0
#: The back-off's search step along the line straight back (m).
REAR_STEP_M = 0.01
#: The progress (m, odometry) that restarts the back-off's stall timeout (ReplanConfig.back_off_timeout_s).
BACK_OFF_PROGRESS_M = 0.005


@dataclass(frozen=True)
class ReplanConfig:
    """How re-planning backs off and how big the shape it adds is."""

    max_replans: int = 5
    back_off_m: float = 0.05  # after a bump, and on until the bumper is seen released (see step 3)
    sighting_back_off_m: float = 0.05  # after a stop for a sighting: the robot stands short of it
    back_off_max_m: float = 0.4  # backing further, while the new leg's start would be within the margin
    start_clearance_m: float = 0.05  # clearance wanted at the new start beyond the monitor's margin
    back_off_speed_mps: float = 0.08
    min_back_speed_mps: float = 0.02  # the creep floor, so the back-off finishes (cf. governor creep)
    rear_clearance_m: float = 0.02
    depth_m: float = 0.2  # how far beyond what was seen the obstacle is assumed to reach
    #: The size prior: the greatest extent (the largest distance between two of its points) assumed of
    #: an unmapped obstacle, a convex thing left on the floor (see prior_bump_shape); 0 turns it off.
    #: Half a metre: what issue 18 names (a bag, a box, a chair's base) is about that across or less,
    #: about 1.5 robot diameters; larger things are furniture, which belongs on the map. It was not
    #: fitted to tools/bench_replan.py, whose boxes (0.2-0.35 m squares, diagonals up to 0.49 m) lie
    #: within it.
    prior_size_m: float = 0.5
    #: Whether a light-bump or wall-sensor sighting gets the prior too (prior_sighting_shape). Off: on
    #: tools/bench_replan.py it made the first Create 2 runs much slower (city_blocks, 1 box: 1.21 → 3.39 ×
    #: the informed plan; cluster_i, 1 box: 1.40 → 2.21): a cone 0.3 m ahead, widened by the prior to
    #: every side, closes passages a box of that extent seldom does.
    prior_sightings: bool = False
    #: A new shape this close to (or touching) one added before is merged with it into their convex hull
    #: (see Replanner._merge); 0 turns merging off. Far below the robot's diameter (0.34 m), so no gap
    #: a robot could pass is closed.
    merge_gap_m: float = 0.05
    #: How far a sighting's shape is widened to each side of the sensor's axis (0: off, the cones only).
    #: Off by default: tools/bench_replan.py measured it on a subset only (see issue 18's report).
    sighting_widen_m: float = 0.0
    back_off_timeout_s: float = 10.0  # backing off without BACK_OFF_PROGRESS_M of progress this long: stalled
    both_span_deg: tuple[float, float] = (-30.0, 30.0)
    side_span_deg: tuple[float, float] = (10.0, 80.0)
    settle_s: float = 0.5  # after a bump's stop, for the wheels to spin down (motors at ≥ 1 m/s²)
    free_margin_m: float = 0.03  # cut out around the robot's disc where it backs off to
    stop_free_m: float = 0.01  # and around its disc where it stopped


@dataclass(frozen=True)
class Leg:
    """A re-planned leg: its reference path, the mission it was planned on, its clearance query."""

    ref: ReferencePath
    mission: Mission
    plan: PlanFile
    clearance_at: Callable[[float, float], float]
    travelled_m: float = 0.0  # driven before this leg (earlier legs and back-offs): the odometry margin's


def _polygon_coords(shape: Polygon) -> list[XY]:
    ring = list(orient(shape, 1.0).exterior.coords)[:-1]
    return [(round(float(x), 4), round(float(y), 4)) for x, y in ring]


def bump_shape(
    pose: tuple[float, float, float], detail: str, radius_m: float, config: ReplanConfig
) -> Polygon:
    """The ring sector of the bumper pressed (from the bump's detail text), rim to ``depth_m`` beyond."""
    x, y, heading = pose
    bearings = _pressed_bearings(detail, config)
    outer = [
        (
            x + (radius_m + config.depth_m) * math.cos(heading + b),
            y + (radius_m + config.depth_m) * math.sin(heading + b),
        )
        for b in bearings
    ]
    inner = [
        (x + radius_m * math.cos(heading + b), y + radius_m * math.sin(heading + b))
        for b in reversed(bearings)
    ]
    return Polygon(outer + inner).buffer(0)


def _pressed_bearings(detail: str, config: ReplanConfig, count: int = 9) -> list[float]:
    """``count`` bearings (rad, from the heading) across the part of the bumper the bump's detail names."""
    if "left and right" in detail:
        lo, hi = config.both_span_deg
    elif "left" in detail:
        lo, hi = config.side_span_deg
    else:
        lo, hi = -config.side_span_deg[1], -config.side_span_deg[0]
    return [math.radians(lo + (hi - lo) * i / (count - 1)) for i in range(count)]


#: The segments of a half-disc's arc in _half_disc (its polygon reaches 1/cos(90°/16) = 1.005 × out).
HALF_DISC_SEGMENTS = 16
#: The contact points prior_bump_shape takes across the pressed part of the bumper.
PRIOR_BEARINGS = 17


def _half_disc(centre: XY, normal_rad: float, radius_m: float) -> Polygon:
    """The points within ``radius_m`` of ``centre`` on the side its normal points to, as a polygon
    that covers it (its edges are tangent to the arc, so its corners reach a little beyond)."""
    step = math.pi / HALF_DISC_SEGMENTS
    reach = radius_m / math.cos(step / 2.0)
    cx, cy = centre
    arc = [
        (
            cx + reach * math.cos(normal_rad - math.pi / 2 + i * step),
            cy + reach * math.sin(normal_rad - math.pi / 2 + i * step),
        )
        for i in range(HALF_DISC_SEGMENTS + 1)
    ]
    return Polygon([*arc, centre])


def _ahead_of(pose: Sequence[float], rear_m: float, reach_m: float) -> Polygon:
    """The floor ahead of the line across the heading ``rear_m`` in front of the pose, to ``reach_m``."""
    x, y, heading = pose[0], pose[1], pose[2]
    ux, uy = math.cos(heading), math.sin(heading)
    side = (-uy * reach_m, ux * reach_m)
    near = (x + rear_m * ux, y + rear_m * uy)
    far = (x + (rear_m + reach_m) * ux, y + (rear_m + reach_m) * uy)
    return Polygon(
        [
            (near[0] - side[0], near[1] - side[1]),
            (far[0] - side[0], far[1] - side[1]),
            (far[0] + side[0], far[1] + side[1]),
            (near[0] + side[0], near[1] + side[1]),
        ]
    )


def prior_bump_shape(
    pose: tuple[float, float, float], detail: str, radius_m: float, config: ReplanConfig
) -> Polygon:
    """Where a convex obstacle of extent up to ``prior_size_m`` pressing the bumper there may lie.

    A convex thing touching the robot's disc at a rim point c lies beyond the disc's tangent at c
    (it does not overlap the disc) and within ``prior_size_m`` of c (its extent): in the half-disc of
    that radius on c's tangent. c is somewhere on the part of the bumper pressed (bump_shape's
    bearings), so the shape is the union of those half-discs over it, kept ahead of the rearmost
    pressed point (the far side of the bumper: a thing that also reaches back beside the robot is
    left to the detour to find, as before, since a straight back-off leaves no start clear of it),
    and with bump_shape (the sector as felt) in it. Not convex: it wraps round the bumper.

    The union is taken over PRIOR_BEARINGS contact points, each half-disc's radius grown by the arc
    between two of them: a point of the half-disc of a contact between two samples is beyond the
    tangent of one of them (all but a sliver at the rim, which bump_shape covers) and within the prior
    plus that arc of it."""
    x, y, heading = pose
    bearings = _pressed_bearings(detail, config, PRIOR_BEARINGS)
    reach = config.prior_size_m + radius_m * abs(bearings[1] - bearings[0])
    halves = [
        _half_disc(
            (x + radius_m * math.cos(heading + b), y + radius_m * math.sin(heading + b)), heading + b, reach
        )
        for b in bearings
    ]
    rear = radius_m * min(math.cos(b) for b in bearings)
    region = unary_union(halves).intersection(_ahead_of(pose, rear, radius_m + 2.0 * reach))
    return unary_union([region, bump_shape(pose, detail, radius_m, config)])


def prior_sighting_shape(warning: EarlyWarning, config: ReplanConfig) -> Polygon | None:
    """Where a convex obstacle of extent up to ``prior_size_m`` seen in the last sightings' cones may
    lie: each cone widened by the half-disc of that radius facing along the sensor's axis (the far side,
    as the sensor looks: a cone only says a part of it is there), as one convex hull, kept ahead of the
    rearmost cone point, with the robot's disc where it saw them cut out of the widened part, and with
    sighting_shape (the cones as seen) in it. A cone is convex, so the union of the half-discs over its
    points is the hull of those at its corners (a Minkowski sum)."""
    detection = warning.last
    seen = sighting_shape(warning, config.depth_m, config.sighting_widen_m)
    if detection is None or seen is None:
        return None
    halves = []
    heading = detection.pose[2]
    rear = math.inf
    for s in detection.sightings:
        axis = math.atan2(s.far[1] - s.near[1], s.far[0] - s.near[0])
        for px, py in s.cone:
            halves.append(_half_disc((px, py), axis, config.prior_size_m))
            dx, dy = px - detection.pose[0], py - detection.pose[1]
            rear = min(rear, dx * math.cos(heading) + dy * math.sin(heading))
    hull = unary_union(halves).convex_hull
    region = hull.intersection(_ahead_of(detection.pose, rear, 4.0 * config.prior_size_m + 1.0))
    disc = Point(detection.pose[0], detection.pose[1]).buffer(warning.radius_m, 64)
    return unary_union([region.difference(disc), seen])  # type: ignore[no-any-return]


def sighting_shape(warning: EarlyWarning, depth_m: float, widen_m: float = 0.0) -> Polygon | None:
    """The cones of the last sightings, pushed ``depth_m`` along each sensor's axis (and, beyond the
    sensor's own rim, ``widen_m`` to each side of it: a cone that caught a box's corner says nothing of
    how far the box reaches sideways), as one convex hull."""
    detection = warning.last
    if detection is None:
        return None
    points: list[XY] = []
    for s in detection.sightings:
        dx, dy = s.far[0] - s.near[0], s.far[1] - s.near[1]
        norm = math.hypot(dx, dy) or 1.0
        ux, uy = dx / norm, dy / norm
        for px, py in s.cone:
            points.append((px, py))
            points.append((px + depth_m * ux, py + depth_m * uy))
            if widen_m > 0.0 and (px, py) != s.near:
                for side in (-1.0, 1.0):
                    wx, wy = -uy * side * widen_m, ux * side * widen_m
                    points.append((px + wx, py + wy))
                    points.append((px + depth_m * ux + wx, py + depth_m * uy + wy))
    return Polygon(points).convex_hull if len(points) >= 3 else None  # type: ignore[return-value]


@dataclass(frozen=True)
class Retreat:
    """A straight back-off from a stop with a new shape on the map (Replanner._retreat)."""

    freed: Any  # the shape merged with those it touches, the robot's disc at the stop cut out; None: none
    absorbed: list[int]  # the indices in Replanner.added merged into it
    credit_m: float  # the least margin those were seen with (inf if none)
    room_m: float  # how far back the rear is known clear on the map as seen (Replanner._rear_room)
    distance_m: float  # how far to back off (Replanner._clear_rear)
    start_room: bool  # the start there has the room the new leg needs (Replanner._start_distance)


@dataclass
class Replanner:
    """Re-plans a run after stops for unmapped obstacles (see the module docstring)."""

    mission: Mission  # the map the plan knew
    plan: PlanFile
    warning: EarlyWarning | None = None
    config: ReplanConfig = field(default_factory=ReplanConfig)
    log: EventLog | None = None
    added: list[list[XY]] = field(default_factory=list)  # the shapes as seen (odometry frame)
    #: The same shapes as the planner and the monitor get them: eroded by the frame credit (see _eroded).
    planned_shapes: list[list[XY]] = field(default_factory=list)
    #: Each shape in ``added``: the margin m it was seen with (its erosion's credit).
    credits_m: list[float] = field(default_factory=list)
    count: int = 0
    backed_m: float = 0.0  # distance backed off so far
    _interrupted: Callable[[], str | None] | None = None

    def handles(self, reason: StopReason) -> bool:
        """True for the stops a re-plan answers (never a cliff, a wheel drop, a lost stream...)."""
        return reason.code in REPLANNABLE

    def known_mission(self, start: Pose | None = None) -> Mission:
        """The mission on the known map plus every shape added (and the given start)."""
        shapes = (*self.mission.world.obstacles, *map(tuple, self.planned_shapes))
        world = World(self.mission.world.boundary, shapes)
        return replace(self.mission, world=world, start=start or self.mission.start)

    def recover(
        self,
        create: Any,
        reason: StopReason,
        expected_mode: Any,
        interrupted: Callable[[], str | None] | None = None,
    ) -> Leg | StopReason:
        """Back off, map, re-plan: the next leg, or the reason the run ends. ``interrupted`` (a signal's
        stop reason, polled like the loop does) is checked every frame of the back-off and before planning."""
        self._interrupted = interrupted
        cfg = self.config
        if self.count >= cfg.max_replans:
            return StopReason(
                reason.code, f"{reason.detail}; no re-plan left (--max-replans {cfg.max_replans})"
            )
        at_stop = create.pose  # the frame that stopped the loop: nothing read since
        if confirm_stop(create) is None:
            return StopReason(reason.code, f"{reason.detail}; the stop before re-planning was not confirmed")
        if reason.code == "bump":
            # Against an obstacle the wheels turn on while the body stands (the encoders count slip until
            # the wheels stop): the body is where the bump was felt. A Create 1 keeps that slip in its
            # distance/angle counters until they are read: let the wheels spin down (the stop is obeyed,
            # the motors still decelerate), then read them, so that slip is not added after the reset.
            settle_until = float(create.clock.now()) + cfg.settle_s
            while float(create.clock.now()) < settle_until:
                create.read_frame()
            if create.model is Model.CREATE1:
                create.query([19, 20])
            # The position only: the heading the wheels' difference turned meanwhile is real (a disc held
            # at one point can still turn about it), and the encoders saw it.
            create.odometry.reset(Pose2D(at_stop[0], at_stop[1], create.pose[2]))
        stop_pose = tuple(float(v) for v in create.pose)
        now = float(create.clock.now())
        seen = self._shape(reason, stop_pose, now)  # type: ignore[arg-type]
        # Back off on the map with the new shape, but with the robot's own disc cut out of it.
        margin = self._margin_now()
        least = cfg.back_off_m if reason.code == "bump" else cfg.sighting_back_off_m
        kind, refused, retreat = self._prior_or_seen(reason, stop_pose, now, seen, margin, least)  # type: ignore[arg-type]
        distance, absorbed = retreat.distance_m, retreat.absorbed
        released_by = retreat.room_m if reason.code == "bump" else None  # after a bump: to the release
        fault = self._back_off(create, stop_pose, distance, expected_mode, released_by)  # type: ignore[arg-type]
        if fault is not None:
            return fault
        why = interrupted() if interrupted is not None else None
        if why is not None:
            return StopReason("interrupted", why)
        start_pose = tuple(float(v) for v in create.pose)
        before = (list(self.added), list(self.credits_m), list(self.planned_shapes))
        added = self._add_from(retreat.freed, start_pose, retreat.credit_m, absorbed)
        self.count += 1
        t0 = time.perf_counter()
        start = Pose(start_pose[0], start_pose[1], start_heading_rad(start_pose[2]))
        leg: Leg | None = None
        failure: str | None = None
        for attempt in ("prior", "seen") if kind == "prior" else ("seen",):
            if attempt == "seen" and kind == "prior":  # the prior closed every way: the shape as seen
                self.added, self.credits_m, self.planned_shapes = before
                added, absorbed = self._add_seen(seen, stop_pose, start_pose)
                kind = "seen"
            mission = self.known_mission(start)
            try:
                leg = self._plan(mission)
                break
            except CreateVcError as error:
                failure = " ".join(str(error).split())
                refused = failure if kind == "prior" else refused
        cpu_s = time.perf_counter() - t0
        self._event(
            now,
            reason,
            stop_pose,
            start_pose,
            distance,
            added,
            leg,
            cpu_s,
            failure,
            len(absorbed),
            kind,
            refused,
        )
        if leg is None:
            return StopReason(
                "no_way", f"{reason.detail}; no way to the goal left after re-plan {self.count}: {failure}"
            )
        if self.warning is not None:
            self.warning.known = KnownMap(self.mission, self.added)
            self.warning.last = None
        return leg

    # -- the steps -----------------------------------------------------------------------------------

    def _shape(self, reason: StopReason, pose: tuple[float, float, float], now: float) -> Any:
        parts = []
        if reason.code == "bump":
            parts.append(bump_shape(pose, reason.detail, self.mission.robot.radius_m, self.config))
        w = self.warning
        if w is not None and w.last is not None and now - w.last.time_s <= SIGHTING_MAX_AGE_S:
            seen = sighting_shape(w, self.config.depth_m, self.config.sighting_widen_m)
            if seen is not None:
                parts.append(seen)
        if not parts:
            return None
        return unary_union(parts).convex_hull

    def _prior_shape(
        self, reason: StopReason, pose: tuple[float, float, float], now: float, seen: Any
    ) -> Any:
        """The size prior's shape for this stop (prior_bump_shape, prior_sighting_shape), with the shape
        as seen (``seen``, from _shape) in it; None when the prior is off or has nothing to add. The
        goal's disc is cut out of the prior's part (the mission puts the robot there: a guess of how
        far a thing reaches gives way to it; the shape as seen never does)."""
        cfg = self.config
        if cfg.prior_size_m <= 0.0 or seen is None:
            return None
        radius = self.mission.robot.radius_m
        parts = []
        if reason.code == "bump":
            parts.append(prior_bump_shape(pose, reason.detail, radius, cfg))
        w = self.warning
        recent = w is not None and w.last is not None and now - w.last.time_s <= SIGHTING_MAX_AGE_S
        if cfg.prior_sightings and recent and w is not None:
            sighted = prior_sighting_shape(w, cfg)
            if sighted is not None:
                parts.append(sighted)
        if not parts:
            return None
        goal = self.mission.goal
        goal_disc = Point(goal.x_m, goal.y_m).buffer(radius + cfg.free_margin_m, 64)
        region = unary_union(parts).difference(goal_disc)
        return unary_union([region, seen])

    def _prior_or_seen(
        self,
        reason: StopReason,
        pose: tuple[float, float, float],
        now: float,
        seen: Any,
        margin_m: float,
        least_m: float,
    ) -> tuple[str, str | None, Retreat]:
        """Which shape to back off and plan with ("prior" or "seen"), why the prior's was not taken
        (None if it was, or there is none), and the back-off with it (_retreat): the size prior's, when
        a straight back-off from ``pose`` on the map with it reaches a start with the room the new leg
        needs (the monitor's margin plus start_clearance_m on the planned map, as _clear_rear asks),
        else the shape as seen."""
        prior = self._prior_shape(reason, pose, now, seen)
        if prior is None:
            return "seen", None, self._retreat(seen, pose, margin_m, least_m)
        retreat = self._retreat(prior, pose, margin_m, least_m)
        if not retreat.start_room:
            why = f"a straight back-off ({retreat.distance_m:.2f} m) leaves no start room beside it"
            return "seen", why, self._retreat(seen, pose, margin_m, least_m)
        return "prior", None, retreat

    def _retreat(
        self, shape: Any, pose: tuple[float, float, float], margin_m: float, least_m: float
    ) -> Retreat:
        """The straight back-off from ``pose`` with ``shape`` added to the map: the shape merged
        (_merge) with the robot's disc at the stop cut out, the rear's known-clear room on the map as
        seen (_rear_room), the distance (at least ``least_m``) and whether the start there has room
        (_start_distance)."""
        freed, absorbed, credit = self._freed(shape, pose)
        as_seen = self._with(freed, skip=absorbed)
        planned = self._with(freed, planned=True, credit_m=min(margin_m, credit), skip=absorbed)
        room = self._rear_room(pose, as_seen)
        distance, start_room = self._start_distance(pose, margin_m, planned, least_m, room)
        return Retreat(freed, absorbed, credit, room, distance, start_room)

    def _merge(self, shape: Any, pose: tuple[float, float, float]) -> tuple[Any, list[int], float]:
        """``shape`` merged with the shapes added before that it touches or comes within merge_gap_m
        of: (their convex hull, the indices in ``added`` it replaces, the least margin those were seen
        with, inf if none). The merged shape's erosion uses the least of that and the margin now, so it
        is eroded no more than any of its parts.

        Why the hull: the unmapped obstacles are boxes, so convex. Two shapes this close that are parts
        of one box: every segment between two points of that box lies in it, so the hull of what was
        seen of it is box, and the gap between the two shapes, which the planner would otherwise route
        into and meet the box a third time, is filled with what is really there. Parts of two boxes:
        the gap between them is under merge_gap_m, far narrower than the robot, so the hull closes no
        passage it could drive (the hull's extra area is pockets whose only way out is that gap).
        Each shape reaches beyond the box (the unseen depth, the cones' width), so the hull may also
        cover floor the robot stands on. Where the hull's extra area reaches more than MERGE_RIM_DEPTH_M
        into the robot's disc at the stop (a sighting's cones and a bumper's sector start on its rim, so
        a hull may graze it; the disc is cut out afterwards), or into the goal's disc, the shapes are
        kept apart: the robot's disc is cut out of every shape, and a hull reaching further round it
        leaves no start the straight back-off can clear (measured: city_blocks, Create 1, 3 boxes,
        "no route leaves room for the localization margin" at the new start with half the radius)."""
        gap = self.config.merge_gap_m
        if gap <= 0.0 or not self.added:
            return shape, [], math.inf
        hull = shape
        absorbed: list[int] = []
        grew = True
        while grew:  # merge transitively: the hull can come close to a shape the new one did not
            grew = False
            for i, piece in enumerate(self.added):
                if i not in absorbed and hull.distance(Polygon(piece)) <= gap:
                    absorbed.append(i)
                    hull = unary_union([hull, Polygon(piece)]).convex_hull
                    grew = True
        if not absorbed:
            return shape, [], math.inf
        union = unary_union([shape, *(Polygon(self.added[i]) for i in absorbed)])
        extra = hull.difference(union)
        radius = self.mission.robot.radius_m
        goal = self.mission.goal
        keep_clear = [
            Point(pose[0], pose[1]).buffer(radius - MERGE_RIM_DEPTH_M, 32),
            Point(goal.x_m, goal.y_m).buffer(radius, 32),
        ]
        if any(extra.intersects(disc) for disc in keep_clear):
            return shape, [], math.inf
        return hull, absorbed, min(self.credits_m[i] for i in absorbed)

    def _freed(self, shape: Any, pose: Sequence[float]) -> tuple[Any, list[int], float]:
        """``shape`` merged (_merge) with the robot's disc where it stopped (``pose``, grown by
        stop_free_m) cut out: (that, the indices in ``added`` merged into it, the least margin those were
        seen with, inf if none); (None, [], inf) for no shape."""
        if shape is None:
            return None, [], math.inf
        merged, absorbed, credit = self._merge(shape, pose)  # type: ignore[arg-type]
        disc = Point(pose[0], pose[1]).buffer(self.mission.robot.radius_m + self.config.stop_free_m, 64)
        return merged.difference(disc), absorbed, credit

    def _add_from(
        self, freed: Any, start_pose: Sequence[float], credit_m: float, absorbed: Sequence[int]
    ) -> list[list[XY]]:
        """Add ``freed`` (from _freed) with the robot's disc at the new start (grown by free_margin_m) cut
        out, in place of the shapes it absorbed, eroded by the margin now or the least margin those were
        seen with (``credit_m``): the pieces added."""
        if freed is not None:
            disc = Point(start_pose[0], start_pose[1]).buffer(
                self.mission.robot.radius_m + self.config.free_margin_m, 64
            )
            freed = freed.difference(disc)
        return self._add(freed, min(self._margin_now(), credit_m), absorbed)  # the margin now, unmerged

    def _add_seen(
        self, seen: Any, stop_pose: Sequence[float], start_pose: Sequence[float]
    ) -> tuple[list[list[XY]], list[int]]:
        """Add the shape as seen (the fallback from the prior's), merged and with the robot's discs at
        the stop and at the new start cut out as recover does: (the pieces added, the indices merged)."""
        if seen is None:
            return [], []
        freed, absorbed, credit = self._freed(seen, stop_pose)
        return self._add_from(freed, start_pose, credit, absorbed), absorbed

    def _with(
        self, shape: Any, planned: bool = False, credit_m: float = 0.0, skip: Sequence[int] = ()
    ) -> Mission:
        """The known map plus the shapes added (but those at the indices in ``skip``, which ``shape``
        replaces) and ``shape``: as seen, or (``planned``) as the planner will get them, eroded by
        ``credit_m`` (see _eroded)."""
        extra = _pieces(shape, self.mission)
        if planned:
            extra = [e for piece in extra for e in _eroded(piece, credit_m, self.mission)]
            shapes = [
                e
                for i, piece in enumerate(self.added)
                if i not in skip
                for e in _eroded(piece, self.credits_m[i], self.mission)
            ]
        else:
            shapes = [piece for i, piece in enumerate(self.added) if i not in skip]
        world = World(
            self.mission.world.boundary,
            (*self.mission.world.obstacles, *map(tuple, shapes), *map(tuple, extra)),
        )
        return replace(self.mission, world=world)

    def _add(self, shape: Any, credit_m: float, replaces: Sequence[int] = ()) -> list[list[XY]]:
        """Add ``shape`` (its pieces in the room), seen with margin ``credit_m``, in place of the shapes
        at the indices ``replaces`` (which it was merged from); the planned shapes follow."""
        pieces = _pieces(shape, self.mission)
        kept = [i for i in range(len(self.added)) if i not in replaces]
        self.added = [self.added[i] for i in kept] + pieces
        self.credits_m = [self.credits_m[i] for i in kept] + [credit_m] * len(pieces)
        self.planned_shapes = [
            e
            for piece, c in zip(self.added, self.credits_m, strict=True)
            for e in _eroded(piece, c, self.mission)
        ]
        return pieces

    def _driven_m(self) -> float:
        """Distance driven so far over every leg and back-off (odometry), the s of the margin m(s)."""
        return (self.warning.travelled_m if self.warning is not None else 0.0) + self.backed_m

    def _margin_now(self) -> float:
        """The localization margin m(s) of the plan's safety model after the distance driven so far."""
        return float(self._base_safety().localization_margin(self._driven_m()))

    def _base_safety(self) -> SafetyModel:
        """The safety model the first plan was certified under (the paper's for a plan without one)."""
        return self.plan.safety or SafetyModel.paper(self.mission.robot)

    def _rear_room(self, pose: tuple[float, float, float], mission: Mission) -> float:
        """How far (up to back_off_max_m, in 1 cm steps) the rear stays known clear on ``mission``'s map
        when backing straight off from ``pose``: to the last step before the clearance, below
        ``rear_clearance_m``, starts closing in on something."""
        from create_vc.planner.workspace import Workspace

        clearance_at = Workspace.from_mission(mission).clearance_at
        x, y, heading = pose
        cfg = self.config
        ok = 0.0
        previous = clearance_at(x, y)
        for i in range(1, int(round(cfg.back_off_max_m / REAR_STEP_M)) + 1):
            d = REAR_STEP_M * i
            c = clearance_at(x - d * math.cos(heading), y - d * math.sin(heading))
            if c < cfg.rear_clearance_m and c < previous:  # closing in on something known: not clear
                break
            ok, previous = d, c
        return ok

    def _clear_rear(
        self,
        pose: tuple[float, float, float],
        mission: Mission,
        margin_m: float,
        planned: Mission,
        least_m: float,
        room_m: float | None = None,
    ) -> float:
        """How far to back straight off: at least ``least_m``, further (up to back_off_max_m) until the
        clearance on the map the new leg is planned and monitored on (``planned``: the shapes eroded)
        exceeds the monitor's margin by ``start_clearance_m``, so the new leg can start; never beyond
        where the rear stops being known clear on ``mission``'s map (the shapes as seen, not eroded):
        ``room_m``, _rear_room's answer, computed here if not given."""
        room = self._rear_room(pose, mission) if room_m is None else room_m
        return self._start_distance(pose, margin_m, planned, least_m, room)[0]

    def _start_distance(
        self,
        pose: tuple[float, float, float],
        margin_m: float,
        planned: Mission,
        least_m: float,
        room_m: float,
    ) -> tuple[float, bool]:
        """_clear_rear's distance within the rear's known-clear ``room_m``, and whether the start there
        has the room the new leg needs (clearance on ``planned`` at least the margin plus
        start_clearance_m): the first such step at or past ``least_m``, else ``room_m`` and whether it
        has that room."""
        from create_vc.planner.workspace import Workspace

        start_clearance_at = Workspace.from_mission(planned).clearance_at
        x, y, heading = pose
        wanted = margin_m + self.config.start_clearance_m
        for i in range(1, int(round(room_m / REAR_STEP_M)) + 1):
            d = REAR_STEP_M * i
            px, py = x - d * math.cos(heading), y - d * math.sin(heading)
            if d >= least_m - 1e-9 and start_clearance_at(px, py) >= wanted:
                return d, True
        px, py = x - room_m * math.cos(heading), y - room_m * math.sin(heading)
        return room_m, start_clearance_at(px, py) >= wanted

    def _back_off(
        self,
        create: Any,
        pose: tuple[float, float, float],
        distance_m: float,
        expected_mode: Any,
        release_within_m: float | None = None,
    ) -> StopReason | None:
        """Drive straight back ``distance_m`` (a trapezoid within accel/decel), watching cliffs and drops.

        With ``release_within_m`` (after a bump), the back-off also needs a checksummed frame showing the
        bumper released: until one does it creeps on past ``distance_m`` at ``min_back_speed_mps``, but
        no further than ``release_within_m`` (where the rear stops being known clear); still pressed
        there, it stops and the run ends (a leg started against the obstacle would stop for the bump
        at once)."""
        cfg = self.config
        x0, y0, heading = pose
        robot = self.mission.robot
        limits = SpeedLimits(cfg.back_off_speed_mps, robot.accel_mps2, robot.decel_mps2)
        speed = 0.0
        began = float(create.clock.now())
        last = began
        travelled = 0.0
        progress_m, progressed_at = 0.0, began  # the stall watchdog's last BACK_OFF_PROGRESS_M step
        planned_m = distance_m
        released = release_within_m is None
        creeping = False  # past the planned distance, on to the bumper's release
        while distance_m > 0.003 or not released:
            frame: SensorFrame = create.read_frame()
            why = self._interrupted() if self._interrupted is not None else None
            if why is not None:
                create.stop()
                self._write("event", t=frame.time_s, event="stop", code="interrupted", detail=why)
                return StopReason("interrupted", why)
            if not frame.queried:
                # Safety decisions from checksummed frames only (DESIGN): a Query List reply never
                # counts as the bumper's release.
                released = released or (7 in frame.values and not frame.values[7] & 0x03)
                values = dict(frame.values)
                # The bumper is still pressed at first (backing off). Ignored for the whole back-off, not
                # only until a frame shows it released: un-masked after that, it was seen pressed again
                # while backing, and a run that reached the goal ended there (tools/bench_replan.py,
                # room-1, Create 1, 3 boxes: a sighting stop braked into the box at the right of the
                # bumper, and the body turned off the box's corner while backing).
                values[7] = values.get(7, 0) & ~0x03
                fault = frame_fault(replace(frame, values=values), expected_mode)
                if fault is not None:
                    create.stop()
                    self._write("event", t=frame.time_s, event="fault", code=fault.code, detail=fault.detail)
                    return fault
            x, y, _ = create.pose
            travelled = -((x - x0) * math.cos(heading) + (y - y0) * math.sin(heading))
            remaining = distance_m - travelled
            dt = max(frame.time_s - last, 1e-3)
            last = frame.time_s
            if travelled >= progress_m + BACK_OFF_PROGRESS_M:
                progress_m, progressed_at = travelled, frame.time_s
            if remaining <= 0.003:
                if released:
                    break
                assert release_within_m is not None
                if travelled >= release_within_m - 0.003:
                    break  # still pressed where the rear stops being clear
                # Creep on to the release at the floor speed, 5 mm at a time (the stop at the release is
                # then from the floor, as at the end of any back-off; the decel target for 5 mm was faster).
                distance_m = min(travelled + 0.005, release_within_m)
                remaining = distance_m - travelled
                creeping = True
            # No progress, not the whole back-off's time: a creep on to the release may take longer.
            if frame.time_s - progressed_at > cfg.back_off_timeout_s:
                create.stop()
                return StopReason(
                    "stalled", f"backing off made no progress for {cfg.back_off_timeout_s:.0f} s"
                )
            target = min(cfg.back_off_speed_mps, math.sqrt(2.0 * limits.decel_mps2 * remaining))
            target = cfg.min_back_speed_mps if creeping else max(target, cfg.min_back_speed_mps)
            # Down as well as up within the limits: the target from the measured remaining distance can
            # fall faster than decel (the pose lags the command), and taking it as is broke the rule.
            speed = rate_limited(speed, target, dt, limits)
            create.drive(-speed, math.inf)
        create.stop()
        self.backed_m += max(travelled, 0.0)
        pressed = {} if released else {"released": False}
        self._write(
            "event",
            t=float(create.clock.now()),
            event="back_off",
            distance=travelled,
            planned=planned_m,
            **pressed,
        )
        if confirm_stop(create) is None:
            return StopReason("unconfirmed", "the stop after backing off was not confirmed")
        if not released:
            return StopReason("bump", f"the bumper was still pressed after backing off {travelled:.2f} m")
        return None

    def _plan(self, mission: Mission) -> Leg:
        from create_vc.plan_file import plan_file_of
        from create_vc.planner import plan_mission
        from create_vc.planner.workspace import Workspace

        cost = str(self.plan.raw.get("cost", "exact"))
        plan = plan_mission(
            mission, cost=cost if cost in ("exact", "paper") else "exact", safety=self.safety()
        )
        plan_file = replace(plan_file_of(plan, f"re-plan {self.count}"), mission=mission)
        ref = ReferencePath.from_plan(plan_file)
        travelled = (self.warning.travelled_m if self.warning is not None else 0.0) + self.backed_m
        return Leg(ref, mission, plan_file, Workspace.from_mission(mission).clearance_at, travelled)

    def safety(self) -> SafetyModel:
        """The model a new leg is certified under and the monitor then enforces: the first plan's, with
        its localization margin carried on from the distance already driven (m(s) grows with s driven,
        not with the new leg's progress), and at least the driven model's Create 2 speed-step reserve.
        One model for the planner and the monitor (issue 13), so a certified leg is flown as planned."""
        base = self._base_safety()
        model = self.warning.model if self.warning is not None else Model(self.mission.robot.model)
        return replace(
            base,
            speed_reserve_mps=max(base.speed_reserve_mps, robot_spec(model).speed_step_mps / 2.0),
            margin_base_m=self._margin_now(),
        )

    # -- the record ----------------------------------------------------------------------------------

    def _write(self, kind: str, **fields: Any) -> None:
        if self.log is not None:
            self.log.write(kind, **fields)

    def _event(
        self,
        t: float,
        reason: StopReason,
        stop_pose: Sequence[float],
        start_pose: Sequence[float],
        back_off_m: float,
        added: list[list[XY]],
        leg: Leg | None,
        plan_cpu_s: float,
        failure: str | None,
        merged: int = 0,
        kind: str = "seen",
        refused: str | None = None,
    ) -> None:
        seen: dict[str, Any] = {"stop": reason.code, "detail": reason.detail}
        w = self.warning
        if w is not None and w.last is not None and t - w.last.time_s <= SIGHTING_MAX_AGE_S:
            seen["sensors"] = [{"sensor": s.sensor, "likely": list(s.likely)} for s in w.last.sightings]
        fields: dict[str, Any] = {
            "t": t,
            "event": "replan",
            "n": self.count,
            "pose": list(stop_pose),
            "seen": seen,
            "obstacles": [[list(p) for p in poly] for poly in added],
            "merged": merged,  # shapes added before that the new one replaced (merged into its hull)
            "shape": kind,  # "prior": the size prior's shape; "seen": the shape as seen (see _prior_or_seen)
            "planned_obstacles": [[list(p) for p in poly] for poly in self.planned_shapes],
            "back_off": back_off_m,
            "start": list(start_pose),
            "plan_cpu": plan_cpu_s,
        }
        if refused is not None:
            fields["prior_refused"] = refused  # why the size prior's shape was not kept
        if leg is not None:
            fields["plan_time"] = leg.ref.travel_time_s
            fields["length"] = leg.ref.length_m
            fields["samples"] = [[round(float(v), 4) for v in row] for row in leg.plan.samples[::2]]
        else:
            fields["failure"] = failure
        self._write("event", **fields)


def start_heading_rad(heading_rad: float) -> float:
    """The heading a re-planned leg starts with: as is, or, within ±2π degrees of 0, whole degrees whose
    radians convert back (mission_to_dict) to exactly that whole number, which the mission check won't
    take for radians typed by mistake (mission.looks_like_radians). math.radians(3) does not: its
    degrees come back as 2.9999999999999996 (and -6, -3, 6 likewise), and each re-plan warned."""
    heading_deg = math.degrees(heading_rad)
    if abs(heading_deg) > 2.0 * math.pi:
        return heading_rad
    whole = round(heading_deg)
    candidate = math.radians(whole)
    for _ in range(4):  # the nearest doubles either side: one of them converts back exactly
        for option in (candidate, math.nextafter(candidate, math.inf), math.nextafter(candidate, -math.inf)):
            if math.degrees(option) == whole:
                return option
        candidate = math.nextafter(candidate, math.inf if math.degrees(candidate) < whole else -math.inf)
    return math.radians(whole)


def _eroded(piece: list[XY], credit_m: float, mission: Mission) -> list[list[XY]]:
    """A shape as the planner and the monitor get it: eroded by the frame credit.

    A shape is measured from the robot's odometry pose, so it carries the odometry error of that moment
    with it: against it the robot's error is only the drift since, not the whole margin m(driven) the
    monitor allows against the map. Eroding it by the margin at the time it was seen (÷√2: the corners
    of a mitred inset stick out by up to √2 × the inset at right angles) and then keeping the full margin
    leaves about the drift since. The erosion stops short of the shape's inradius, so a core at least
    2 × CORE_HALF_WIDTH_M wide stays (the planner then still routes around where the obstacle was).
    """
    poly = Polygon(piece)
    inradius = poly.exterior.distance(polylabel(poly, 0.005))
    inset = min(credit_m / math.sqrt(2.0), max(inradius - CORE_HALF_WIDTH_M, 0.0))
    if inset <= 0.002:
        return [piece]
    return _pieces(poly.buffer(-inset, join_style="mitre"), mission) or [piece]


def _pieces(shape: Any, mission: Mission) -> list[list[XY]]:
    """The shape clipped to the room, as simple polygons (the mission's obstacle form)."""
    if shape is None or shape.is_empty:
        return []
    room = Polygon(mission.world.boundary)
    clipped = shape.intersection(room).buffer(0)
    polys: Sequence[Polygon]
    if isinstance(clipped, Polygon):
        polys = [clipped]
    elif isinstance(clipped, MultiPolygon):
        polys = list(clipped.geoms)
    else:
        polys = [g for g in getattr(clipped, "geoms", []) if isinstance(g, Polygon)]
    out = []
    for poly in polys:
        poly = poly.simplify(0.002)
        if poly.is_empty or poly.area < 1e-4 or not isinstance(poly, Polygon):
            continue
        out.append(_polygon_coords(Polygon(poly.exterior)))
    return out
