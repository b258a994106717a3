"""Early warning: the proximity sensors see an obstacle the map does not hold; slow down, mark it, stop.

Create 2 streams its six light bumps (packets 45–51, firmware_protocol/proximity.py for where they
look); Create 1 has one wall sensor on the right (8, 27). Each frame, every sensor that fires is checked
against the map the plan was made on (plus the obstacles re-planning added): if a known edge lies in
the sensor's cone within its assumed reach (widened by the odometry margin), the known map explains it
(a wall the path passes close to) and nothing happens. Otherwise the detection is *unmapped*:

1. The commanded speed is cut at once to ``warn_speed_mps`` (0.1 m/s) and held there until the robot
   has driven ``hold_m`` past the last unmapped detection; from there the governor accelerates again
   at the mission's accel. The cut is faster than the mission's decel: like a stop for a fault (DESIGN,
   safety rules), it is a reaction to an obstacle the certificate did not know about, and slowing down
   only ever adds braking margin against the known obstacles.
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
at contact, with t = 45 ms (a frame to see it, the command in flight, the wheels' response). The light
bumps' signals warn at ``warn_signal`` (the simulator's surfaces reach it at about 0.15 m: sim/proximity.py);
at the firmware's top speed, 0.5 m/s, the wheels are down to 0.1 m/s after (0.5² − 0.1²)/(2·1.0) +
0.5·0.045 = 0.14 m, so a detection at 0.15 m means any contact is at 0.1 m/s or less, a speed at which a
robot vacuum's bumper is meant to meet furniture. The ranges are assumptions about the surfaces: libcreate's
maintainers found the signal gives no metric distance across materials (AutonomyLab/libcreate #3), so
on a real robot the warning threshold must be checked against the darkest obstacle expected. With only
the bits (a stream at 19200 baud carries no light bumps at all: see driver/create.py), a Create 2 warns
at the bit range, 0.10 m, enough for contact at ≤ 0.1 m/s from up to 0.41 m/s.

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
    _hold_until_m: float = -math.inf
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
            on_path = state.phase == "track" and any(
                _near_path(
                    s.likely if s.bit else s.far,
                    ctx.ref,
                    state.s_m,
                    cfg.lookahead_m,
                    self.radius_m + cfg.path_margin_m,
                )
                for s in found
                if s.bit or self._stops_on_signal
            )
            detection = Detection(now, pose, found, on_path)
            self.last = detection
            if not self._was_warning or on_path:
                self.detections += 1
                self._log(detection)
            self._hold_until_m = state.travelled_m + cfg.hold_m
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
        cap = cfg.warn_speed_mps
        if command.kind != "drive" or command.speed_mps <= cap:
            return result
        capped = replace(state, speed_mps=min(state.speed_mps, cap), sent_mps=min(state.sent_mps, cap))
        record = {**result.record, "v_cmd": min(float(result.record.get("v_cmd", cap)), cap), "v_sent": cap}
        record["warning"] = [s.sensor for s in found] or ["hold"]
        return StepResult(capped, replace(command, speed_mps=cap), record, result.events, result.fault)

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
