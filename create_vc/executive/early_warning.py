"""Early warning: the proximity sensors see an obstacle the map does not hold; slow down, mark it, stop.

Create 2 streams its six light bumps (packets 45–51, firmware_protocol/proximity.py for where they
look); Create 1 has one wall sensor on the right (8, 27). Each frame, every sensor that fires is checked
against the map the plan was made on (plus the obstacles re-planning added): if a known edge lies in
the sensor's cone within its assumed reach (widened by the odometry margin), the known map explains it
(a wall the path passes close to) and nothing happens. Otherwise the detection is *unmapped*:

1. The commanded speed is cut at once to ``warn_speed_mps`` (0.1 m/s), or on a Create 2 for a
   sighting beside the path to the higher ``off_path_cap_mps`` (0.40 m/s, derived below), and held
   there until the robot has driven ``hold_m`` past the last unmapped detection; from there the
   governor accelerates again at the mission's accel. The cut is faster than the mission's decel:
   like a stop for a fault (DESIGN, safety rules), it is a reaction to an obstacle the certificate did
   not know about, and slowing down only ever adds braking margin against the known obstacles.
2. The likely position is marked: for each sensor that fired, the stretch of its axis from the rim
   out to the assumed range (``bit_range_m`` if its bit is set, else ``detect_range_m``), logged as an
   ``early_warning`` event and kept for re-planning (``last``).
3. If the stretch's middle (the likely point) lies in the corridor the robot's disc sweeps along the
   path ahead, the obstacle is on the way: the robot stops before touching it (an ``obstacle`` stop:
   exit 1, or a re-plan with ``--replan``). The bit decides it (its likely point in the corridor); with
   ``stop_on_signal`` (off by default, see WarningConfig) a light bump's signal alone stops the robot
   too, at about 0.15 m, if the far end of its reach lies in the corridor: a stop is the same firmware
   deceleration as the cut to ``warn_speed_mps``, carried on to 0, so the contact-speed bound below
   holds for it as well. Create 1's wall sensor stops on its bit only: it looks sideways, and its
   signal sees the boxes the robot passes.

Why 0.1 m/s, and the assumed range. The governor brakes at the mission's decel (0.1 m/s² in the
paper's missions); the firmware stops a wheel far harder, at its motors' limit (robot_spec's
wheel_accel_mps2, 1.0 m/s², which the simulator's motors also use). From speed v, a detection at
distance d from the rim leaves
    v_c² = v² − 2·a_fw·(d − v·t)
at contact, with t = ``reaction_s`` = 45 ms (a frame to see it, the command in flight, the wheels'
response). The light bumps' signals warn at ``warn_signal`` (the simulator's surfaces reach it at about
0.15 m: sim/proximity.py); at the firmware's top speed, 0.5 m/s, the wheels are down to 0.1 m/s after
(0.5² − 0.1²)/(2·1.0) + 0.5·0.045 = 0.14 m, so a detection at 0.15 m means any contact is at 0.1 m/s or
less, a speed at which a robot vacuum's bumper is meant to meet furniture. The ranges are assumptions
about the surfaces: libcreate's maintainers found the signal gives no metric distance across materials
(AutonomyLab/libcreate #3), so on a real robot the warning threshold must be checked against the darkest
obstacle expected. With only the bits (a stream at 19200 baud carries no light bumps at all: see
driver/create.py), a Create 2 warns at the bit range, 0.10 m, enough for contact at ≤ 0.1 m/s from up to
0.41 m/s.

Beside the path: a higher cap (issue 18). The same argument bounds a sighting that is *not* on the way:
the obstacle is in the light bumps' view beside the corridor; to touch it the robot must come nearer,
and before it does, a front light bump's bit fires with its likely point in the corridor (the bit range
from the rim, 0.10 m) and stops the robot. So the robot may pass it at any v with
v_c(v, d = ``bit_range_m``) ≤ ``warn_speed_mps``: solving v² + 2·a_fw·t·v − (v_c² + 2·a_fw·d) = 0,

    v_off = −a_fw·t + √((a_fw·t)² + v_c² + 2·a_fw·d)   (0.4155 m/s for 1.0 m/s², 45 ms, 0.10 m, 0.1 m/s),

less half of robot_spec's ``speed_step_mps``: Create 2 rounds each wheel to 28.5 mm/s steps and the
executive's dither keeps the mean within half a step of the command (dither.py), so the cap commanded
is v_off − 0.014 = 0.401 m/s (``off_path_cap_mps``). It holds ``hold_m`` past the last such sighting,
and gives way to ``warn_speed_mps`` (held as before) whenever the argument does not cover the frame:

- the sighting might be on the way: a bit whose likely point, or a signal (no bit) whose far end, lies
  in the corridor (the crawl to the bit's stop stays at 0.1 m/s); a detection outside the 'track' phase;
- no bit can stop it: the bits are not in the frame (packet 45 missing), or the model is Create 1,
  whose only sensor looks right (a box straight ahead is found by the bumper), so Create 1 keeps
  0.1 m/s for every detection;
- the robot's view does not cover where it goes next: a point of the path within ``hold_m`` plus the
  firmware's stop from the cap lies outside the light bumps' fan (the outermost cone's edge, ±75°)
  seen from the robot, as on a tight turn toward the side;
- the pose may drift too fast for the corridor test: the test is relative (the sighting's point and
  the robot carry the same odometry error, and the controller steers the estimated pose along the
  path, so the true robot sweeps the corridor shifted by that error: a constant error cancels), but
  the error may change over the distance ahead. The front light bumps' likely points (±38°) sit
  (r + 0.05)·sin 38° from the heading line, 5.5 cm inside the corridor's edge; if the safety model's
  localization margin m(s) grows by that much over ``hold_m`` plus the stop, the cap stays 0.1 m/s
  (it grows 1 cm/m in the shipped missions: 2.5 mm over those 0.25 m).

The bit range as the distance left to contact is the approximation the on-path stop already rests on:
it is exact for a face met head-on, but a lone point met near ±45° on the rim is first inside a bit's
cone about 6 cm before contact (the cones' edges are 5° to 7° apart), so the benchmark
(tools/bench_replan.py) and tests/executive/test_offpath_cap.py check the true contact speeds too.

Create 1's wall sensor looks right only: it slows the robot for a box passing on its right, but a box
straight ahead is found by the bumper.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

from shapely.geometry import LineString, MultiLineString, Polygon
from shapely.geometry import Point as Point_
from shapely.ops import unary_union

from create_vc.executive.controller import Command, StepResult
from create_vc.executive.monitor import StopReason
from create_vc.mission import Mission
from firmware_protocol import Model
from firmware_protocol.proximity import ProximitySensor, proximity_packets, proximity_sensors
from firmware_protocol.robot_spec import robot_spec

Point = tuple[float, float]


@dataclass(frozen=True)
class WarningConfig:
    """The early warning's thresholds and assumptions (see the module docstring for the derivation)."""

    warn_speed_mps: float = 0.1  # cap after an unmapped detection; the contact speed it guarantees
    warn_signal: int = 110  # a light-bump or wall signal at least this is a detection (0..4095)
    detect_range_m: float = 0.16  # assumed farthest surface that reaches warn_signal (m from the rim)
    bit_range_m: float = 0.10  # assumed farthest surface that sets a light bump's bit
    wall_bit_range_m: float = 0.05  # Create 1: the wall sensor's bit
    hold_m: float = 0.15  # keep the cap this far past the last unmapped detection
    explain_tolerance_m: float = (
        0.04  # a known edge this close to the cone (plus odometry margin) explains it
    )
    lookahead_m: float = 1.0  # path ahead checked for an obstacle on the way
    path_margin_m: float = 0.02  # an obstacle within radius + this of the path is on the way
    #: Stop for a light bump's signal on the way, not only its bit: the stop comes ~6 cm earlier, with no
    #: crawl at warn_speed_mps to the bit range. Off by default: on tools/bench_replan.py's 30 Create 2
    #: runs it stopped again for boxes the bit lets the robot pass (1.80 re-plans a run against 1.53;
    #: the median time 1.58 × the informed plan against 1.46), which cost more than the crawl saved.
    stop_on_signal: bool = False
    #: From a detection to the wheels' response: a frame to see it, the command in flight, the motors
    #: (the contact-speed bound's t; module docstring).
    reaction_s: float = 0.045
    #: Cap a Create 2 sighting beside the path at off_path_cap_mps instead of warn_speed_mps (issue 18).
    off_path_cap: bool = True


def contact_speed_mps(speed_mps: float, distance_m: float, accel_mps2: float, reaction_s: float) -> float:
    """The speed left at contact when the firmware stops the wheels at ``accel_mps2`` for an obstacle
    detected ``distance_m`` ahead at ``speed_mps``, after ``reaction_s``: √(v² − 2·a·(d − v·t)), 0 if
    the robot stops first (module docstring)."""
    left = speed_mps * speed_mps - 2.0 * accel_mps2 * (distance_m - speed_mps * reaction_s)
    return math.sqrt(left) if left > 0.0 else 0.0


def off_path_bound_mps(model: Model | str, config: WarningConfig) -> float:
    """v_off: the speed from which a stop begun at a bit's detection at ``bit_range_m`` leaves contact at
    ``warn_speed_mps`` (the positive root of v² + 2·a·t·v − (v_c² + 2·a·d) = 0, a = robot_spec's
    wheel_accel_mps2, t = ``reaction_s``)."""
    a, t = robot_spec(model).wheel_accel_mps2, config.reaction_s
    v_c, d = config.warn_speed_mps, config.bit_range_m
    return -a * t + math.sqrt((a * t) ** 2 + v_c * v_c + 2.0 * a * d)


def off_path_cap_mps(model: Model | str, config: WarningConfig) -> float:
    """The cap for a sighting beside the path: v_off less half a speed step (Create 2's wheels are
    rounded to steps; the dither keeps the mean within half a step of the command), never below
    ``warn_speed_mps``. Create 1 (no sensor ahead, so no bit can stop it) and ``off_path_cap`` False:
    ``warn_speed_mps``."""
    if Model(model) is Model.CREATE1 or not config.off_path_cap:
        return config.warn_speed_mps
    step = robot_spec(model).speed_step_mps
    return max(config.warn_speed_mps, off_path_bound_mps(model, config) - step / 2.0)


@dataclass(frozen=True)
class Sighting:
    """One sensor's unmapped detection: the sensor, its signal, and where the obstacle may be (world)."""

    sensor: str
    signal: int
    bit: bool
    near: Point  # the sensor's origin on the rim
    far: Point  # the farthest point of its axis the obstacle may be at
    cone: tuple[Point, ...]  # the region it may be in: the cone from the rim to the assumed range

    @property
    def likely(self) -> Point:
        """The middle of the stretch: the single point logged as the obstacle's likely position."""
        return ((self.near[0] + self.far[0]) / 2.0, (self.near[1] + self.far[1]) / 2.0)


@dataclass(frozen=True)
class Detection:
    """The unmapped sightings of one frame, where the robot was, and whether one is on the way."""

    time_s: float
    pose: tuple[float, float, float]
    sightings: tuple[Sighting, ...]
    on_path: bool = False

    def describe(self) -> str:
        names = ", ".join(s.sensor for s in self.sightings)
        x, y = self.sightings[0].likely
        kind = "wall sensor" if self.sightings[0].sensor == "wall" else "light bump"
        return f"{kind} {names} near ({x:.2f}, {y:.2f})"


class EventLog(Protocol):
    def write(self, kind: str, **fields: Any) -> None: ...


class KnownMap:
    """The edges the plan knows (walls, the mission's obstacles, obstacles re-planning added), and the
    obstacles' areas."""

    def __init__(self, mission: Mission, extra: Sequence[Sequence[Point]] = ()) -> None:
        rings = [[*mission.world.boundary, mission.world.boundary[0]]]
        for polygon in (*mission.world.obstacles, *extra):
            rings.append([*polygon, polygon[0]])
        self.edges = MultiLineString([[(float(x), float(y)) for x, y in ring] for ring in rings])
        areas = [Polygon(p) for p in (*mission.world.obstacles, *extra) if len(p) >= 3]
        self.areas = unary_union([a if a.is_valid else a.buffer(0) for a in areas]) if areas else None

    def explains(self, cone: Sequence[Point], tolerance_m: float) -> bool:
        """True if a known edge comes within ``tolerance_m`` of the cone, or the cone lies in a known
        obstacle. The second matters for the shapes re-planning added: they reach beyond the box they
        stand for (replan.py), so the robot's rim may drive into one's outer band, and a cone wholly
        inside it crosses no edge; it sees what the map already holds (issue 18: on room-6, Create 1,
        2 boxes, such a wall-sensor sighting of a mapped box cost a sixth re-plan)."""
        region = Polygon(cone).buffer(tolerance_m)
        if region.intersects(self.edges):
            return True
        return self.areas is not None and bool(region.intersects(self.areas))


def _cone(origin: Point, look_rad: float, half_width_rad: float, reach_m: float) -> tuple[Point, ...]:
    ox, oy = origin
    a, b = look_rad - half_width_rad, look_rad + half_width_rad
    return (
        (ox, oy),
        (ox + reach_m * math.cos(a), oy + reach_m * math.sin(a)),
        (ox + reach_m * math.cos(look_rad), oy + reach_m * math.sin(look_rad)),
        (ox + reach_m * math.cos(b), oy + reach_m * math.sin(b)),
    )


@dataclass
class EarlyWarning:
    """The per-run watcher the executive's loop calls on every stream frame (``apply``)."""

    model: Model
    radius_m: float
    known: KnownMap
    config: WarningConfig = field(default_factory=WarningConfig)
    log: EventLog | None = None
    #: The last unmapped detection (for re-planning) and every one so far.
    last: Detection | None = None
    detections: int = 0
    travelled_m: float = 0.0  # the loop's distance driven at the last step (for the next leg's margin)
    _hold_until_m: float = -math.inf  # the cap holds to here (off_path_cap_mps past _slow_until_m)
    _slow_until_m: float = -math.inf  # warn_speed_mps holds to here
    _was_warning: bool = False

    @classmethod
    def for_mission(
        cls,
        mission: Mission,
        model: Model | str,
        log: EventLog | None = None,
        config: WarningConfig | None = None,
    ) -> EarlyWarning:
        return cls(Model(model), mission.robot.radius_m, KnownMap(mission), config or WarningConfig(), log)

    @property
    def _stops_on_signal(self) -> bool:
        """A light bump's signal alone may stop the robot (Create 2, ``stop_on_signal``); the wall
        sensor's bit only (it looks sideways: its signal sees boxes the robot passes)."""
        return self.config.stop_on_signal and self.model is not Model.CREATE1

    def stream_ids(self, create: Any) -> tuple[int, ...]:
        """The driver's default stream set plus the proximity packets it lacks, if that fits the baud's
        15 ms budget; else the bits alone (45 or 8) if they fit; else the default set (no warning)."""
        base = tuple(create.default_stream_ids)
        packets = proximity_packets(self.model)
        for extra in (packets, packets[:1]):
            ids = (*base, *(p for p in extra if p not in base))
            if create.fits_stream(ids):
                return ids
        return base

    @property
    def sensors(self) -> tuple[ProximitySensor, ...]:
        return proximity_sensors(self.model)

    def sightings(
        self, values: Mapping[int, int], pose: tuple[float, float, float], drift_m: float = 0.0
    ) -> tuple[Sighting, ...]:
        """The unmapped sightings in one frame's values at the odometry ``pose``."""
        cfg = self.config
        x, y, heading = pose
        found: list[Sighting] = []
        for sensor in self.sensors:
            if sensor.bit_packet not in values and sensor.signal_packet not in values:
                continue
            bit = bool(values.get(sensor.bit_packet, 0) & sensor.bit_mask)
            signal = int(values.get(sensor.signal_packet, 0))
            if not bit and signal < cfg.warn_signal:
                continue
            wall = self.model is Model.CREATE1
            reach = (cfg.wall_bit_range_m if wall else cfg.bit_range_m) if bit else cfg.detect_range_m
            if wall and not bit:
                reach = max(reach, cfg.wall_bit_range_m)
            rim = heading + sensor.rim_bearing_rad
            origin = (x + self.radius_m * math.cos(rim), y + self.radius_m * math.sin(rim))
            look = heading + sensor.look_bearing_rad
            cone = _cone(origin, look, sensor.half_width_rad, reach)
            if self.known.explains(cone, cfg.explain_tolerance_m + drift_m):
                continue
            far = (origin[0] + reach * math.cos(look), origin[1] + reach * math.sin(look))
            found.append(Sighting(sensor.name, signal, bit, origin, far, cone))
        return tuple(found)

    def apply(
        self, values: Mapping[int, int], pose: tuple[float, float, float], result: StepResult, ctx: Any
    ) -> StepResult:
        """The loop step's result after the early warning: as is, capped at the warning speed, or a stop."""
        cfg = self.config
        state = result.state
        self.travelled_m = state.travelled_m
        drift = float(result.record.get("odometry_margin", 0.0))
        found = self.sightings(values, pose, drift)
        now = float(result.record.get("t", 0.0))
        if found:
            tracking = state.phase == "track"
            # Whether each sighting's point (a bit's likely point, a signal's far end) lies in the corridor
            # ahead: the stop asks it of the bits (and signals with stop_on_signal), the cap of them all.
            in_corridor = [
                tracking
                and _near_path(
                    s.likely if s.bit else s.far,
                    ctx.ref,
                    state.s_m,
                    cfg.lookahead_m,
                    self.radius_m + cfg.path_margin_m,
                )
                for s in found
            ]
            on_path = any(
                near for s, near in zip(found, in_corridor, strict=True) if s.bit or self._stops_on_signal
            )
            detection = Detection(now, pose, found, on_path)
            self.last = detection
            if not self._was_warning or on_path:
                self.detections += 1
                self._log(detection)
            self._hold_until_m = state.travelled_m + cfg.hold_m
            if on_path or not self._beside(in_corridor, values, pose, result, ctx):
                self._slow_until_m = self._hold_until_m
            self._was_warning = True
            if on_path:
                stopped = replace(state, speed_mps=0.0, sent_mps=0.0, turn_mps=0.0)
                record = {**result.record, "v_cmd": 0.0, "warning": [s.sensor for s in found]}
                reason = StopReason("obstacle", f"unmapped obstacle ahead: {detection.describe()}")
                return StepResult(stopped, Command("stop"), record, result.events, reason)
        else:
            self._was_warning = False
        if state.travelled_m > self._hold_until_m or state.phase != "track":
            return result
        command = result.command
        slow = state.travelled_m <= self._slow_until_m
        cap = cfg.warn_speed_mps if slow else off_path_cap_mps(self.model, cfg)
        if command.kind != "drive" or command.speed_mps <= cap:
            return result
        capped = replace(state, speed_mps=min(state.speed_mps, cap), sent_mps=min(state.sent_mps, cap))
        record = {**result.record, "v_cmd": min(float(result.record.get("v_cmd", cap)), cap), "v_sent": cap}
        record["warning"] = [s.sensor for s in found] or ["hold"]
        return StepResult(capped, replace(command, speed_mps=cap), record, result.events, result.fault)

    def _beside(
        self,
        in_corridor: Sequence[bool],
        values: Mapping[int, int],
        pose: tuple[float, float, float],
        result: StepResult,
        ctx: Any,
    ) -> bool:
        """True if the off-path argument (module docstring) covers this frame's sightings, so the
        higher cap may hold: Create 2 tracking, its bits streamed, the localization margin within the
        front light bumps' slack, no sighting that might be on the way, and the path within ``hold_m``
        plus the stop from the cap inside the light bumps' fan. ``in_corridor``: for each sighting, whether
        its point lies in the corridor ahead (apply)."""
        cfg = self.config
        cap = off_path_cap_mps(self.model, cfg)
        state = result.state
        if cap <= cfg.warn_speed_mps or state.phase != "track":
            return False
        if any(s.bit_packet not in values for s in self.sensors):
            return False
        accel = robot_spec(self.model).wheel_accel_mps2
        ahead = cfg.hold_m + cap * cap / (2.0 * accel) + cap * cfg.reaction_s
        if _margin_growth_m(ctx, state.s_m, ahead) >= self._pose_slack_m:
            return False
        if any(in_corridor):
            return False
        return _path_in_view(ctx.ref, state.s_m, ahead, pose, self.radius_m, self._fan_rad)

    @property
    def _fan_rad(self) -> float:
        """Half the light bumps' fan: the outermost cone's edge from the heading (75° for the layout)."""
        return max(abs(s.look_bearing_rad) + s.half_width_rad for s in self.sensors)

    @property
    def _pose_slack_m(self) -> float:
        """How far inside the corridor's edge the front light bumps' bit likely points sit (the sensors
        within ±45° of the heading; 5.5 cm for a 0.17 m radius): the pose error the on-path stop for an
        obstacle at the corridor's edge tolerates."""
        front = [s for s in self.sensors if abs(s.look_bearing_rad) <= math.pi / 4.0]
        if not front:
            return 0.0
        reach = self.radius_m + self.config.bit_range_m / 2.0
        offset = max(abs(reach * math.sin(s.look_bearing_rad)) for s in front)
        return self.radius_m + self.config.path_margin_m - offset

    def _log(self, detection: Detection) -> None:
        if self.log is None:
            return
        self.log.write(
            "event",
            t=detection.time_s,
            event="early_warning",
            pose=list(detection.pose),
            on_path=detection.on_path,
            sensors=[
                {"sensor": s.sensor, "signal": s.signal, "bit": s.bit, "likely": list(s.likely)}
                for s in detection.sightings
            ],
        )


def _near_path(point: Point, ref: Any, s_m: float, lookahead_m: float, within_m: float) -> bool:
    """True if ``point`` lies within ``within_m`` of the path from ``s_m`` on: in the corridor the robot's
    disc sweeps. For a bit, the sighting's likely point, not the whole stretch: the stretch starts on the
    robot's own rim, inside the corridor for every sensor; the cap covers a likely point that is wrong.
    For a signal alone (stop_on_signal), the stretch's far end: the signal reaches farther than the bit,
    so only a sighting whose every possible place is in the corridor stops the robot this early (a box
    passed 4 cm beside the robot's side lights the diagonal sensors' signals, and is not on the way)."""
    end = min(s_m + lookahead_m, ref.length_m)
    if end - s_m < 1e-6:
        return False
    n = max(2, int(math.ceil((end - s_m) / 0.05)) + 1)
    path = LineString([ref.at(s_m + (end - s_m) * i / (n - 1))[:2] for i in range(n)])
    return bool(path.distance(Point_(point)) < within_m)


def _margin_growth_m(ctx: Any, s_m: float, ahead_m: float) -> float:
    """How much the localization margin m(s) the loop's safety model allows grows over the next
    ``ahead_m`` (0 if the context carries no model, as in unit tests of one step)."""
    model = getattr(getattr(ctx, "limits", None), "model", None)
    if model is None:
        return 0.0
    margins = model.localization_margin([s_m, s_m + ahead_m])
    return float(margins[1] - margins[0])


def _path_in_view(
    ref: Any, s_m: float, ahead_m: float, pose: tuple[float, float, float], radius_m: float, fan_rad: float
) -> bool:
    """True if every point of the path from ``s_m`` to ``s_m + ahead_m`` farther than ``radius_m`` from
    the robot lies within ``fan_rad`` of its heading (the light bumps' view), seen from ``pose``."""
    x, y, heading = pose
    end = min(s_m + ahead_m, ref.length_m)
    n = max(2, int(math.ceil((end - s_m) / 0.02)) + 1)
    for i in range(n):
        px, py = ref.at(s_m + (end - s_m) * i / (n - 1))[:2]
        dx, dy = px - x, py - y
        if math.hypot(dx, dy) <= radius_m:
            continue
        off = math.atan2(dy, dx) - heading
        if abs(math.atan2(math.sin(off), math.cos(off))) > fan_rad:
            return False
    return True
