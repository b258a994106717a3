"""Compile a certified plan into a Create 1 OI script (≤ 100 bytes) that drives it with no host attached.

A Create 1 script is a list of OI commands the robot replays on Play Script (153). Motion is a
sequence of *steps*: a Drive (137) at constant velocity and radius, held until a Wait Distance (156),
Wait Angle (157) or Wait Time (155) completes. Each step costs 8 bytes, so a script holds about 11.

Speed steps.  The plan's v(s) is approximated by a staircase that never goes above E: a step of
commanded speed u over the stretch [s0, s1] needs u ≤ min E(s) over that stretch, where E is the
envelope below. The firmware changes speed at its own rate (a real Create 1: roughly 0.5..1 m/s²;
the simulator: 1.5 m/s² per wheel), so a step *down* must be commanded before the slower zone: the
robot slowing from u at the firmware's lowest assumed deceleration a_b must stay under E, i.e.
u² ≤ E(s')² + 2·a_b·(s' − s1) for every s' beyond the step. Both conditions together are
u ≤ min over [s0, s1] of B(s), with B the backward pass of E at a_b (B² = min_{s'≥s} E(s')² + 2a_b(s'−s)).
The best staircase with k steps per segment is an exact dynamic programme on a 5 mm grid, and the
steps are shared between segments by a knapsack over travel time; speeds round down to whole mm/s.

The envelope E, and the one exception to "never above the plan".  E = the plan's v(s), except on
the *rest ramps*: the stretch from a rest point (where a driving leg starts) until the plan's speed
first reaches the free limit profile F, and the stretch after it last leaves F before the next rest.
There the plan ramps from 0 at the mission's accel, which no step can follow (a step from rest jumps
at the firmware's rate), so there only E = F: the maximal profile (forward at the mission's accel,
backward at its decel, no rest boundary conditions) under the mission's own limit curve
min(d⁻¹(c(q) − allowance), max_speed, √(a_lat·R) on arcs, the outer wheel's 500 mm/s), where
allowance = min(``path_allowance_m``, c/2) (3 cm: an open-loop robot strays from the path). E is also
capped by that limit everywhere. So a step may exceed the plan's speed only on a rest ramp, and there
it never exceeds the braking limit d⁻¹(c − allowance) at any point of its stretch (nor that limit's
backward pass at the firmware's lowest deceleration); whether the braking constraint then really holds
is not assumed but verified on the predicted motion, as below. The rule is the same for every step.

Braking check.  The compiled bytes are replayed on the firmware model (``predict``), which includes
the robot's own step response: a step from rest accelerating at the firmware's rate, slowing down
ahead of each step-down, the coast to each rest. The compiler requires c(q) ≥ d(v) over the whole
predicted motion, with the mission's decel and reaction time, bounded between ticks too
(``tick_margins``: clearance is 1-Lipschitz and speed is monotone within a tick). Where the bound
fails (the robot strays more than the allowance, e.g. a heading error of a few tenths of a degree
after an arc, from Wait Distance ending on a 15 ms tick, carried along a 10 m line), the speed at that
path position (±3 cm) is capped at d⁻¹(c_predicted − ℓ/2 − 1 cm) and the script compiled again; caps
only tighten, up to 8 rounds. A plan whose script still fails is not emitted: a coarser re-fit is
tried, else PlanningError (exit 2). The guarantee is for the firmware model given (``FirmwareModel``):
``slow_firmware`` reports the same replay with wheels at ``decel_bound_mps2``, where the heading after
each arc differs and the margin can be negative; a real robot needs its rate measured
(``--firmware-accel``).

Arcs are Drive with the radius in mm and Wait Distance along the arc (mm resolution, better than
Wait Angle's 1°); their speed is capped so the outer wheel stays within 500 mm/s. Turns in place
spin at ``spin_wheel_speed_mps`` with Wait Angle, then stop and settle (Drive 0, Wait Time). The
last step of a leg commands the stop u²/(2·a) before the rest point (a = the nominal firmware
acceleration), so the robot coasts to rest on it.

Fitting.  A plan whose pieces need more than 100 bytes even at one step each (or whose script fails
the braking check) is re-fitted: its corner polyline is simplified (Douglas-Peucker, chords kept in
free space) with growing tolerance, re-filleted, re-profiled and re-certified by create_vc.planner.trajectory,
and the finest fit that passes is compiled; "the plan" of the rules above is then that re-fit. When
none fits, the error says by how many bytes the plan is over, and what its coarsest certified re-fit
needs (bytes, plan time).

Prediction.  ``predict`` replays the bytes on a model of the firmware (``_Engine``: wheels slew at
the nominal rate each 15 ms tick, waits end on the first tick past their target, as the simulator
does). The compiler uses it to correct each arc's wait and each spin's speed and angle so the
heading comes out right (``_refine_turns``), for the braking check above, and to report the predicted
time, end pose and least braking margin, also for a firmware at the slowest assumed rate.

Bumps.  While a wait runs the Create 1 ignores all input, so nothing in a script can react to a
bump; Safe mode's reflexes (cliff, wheel drop) still stop the motors and drop to Passive, where the
remaining Drive commands do nothing. See ``BUMP_NOTE``. No script layout gets around this: a script
has no branch, and each wait ends on one condition only, so a leg ended by Wait Event 5 (bump) has no
distance, and one ended by Wait Distance cannot see a bump. Checking between short legs (Drive 0, Wait
Event -5 "no bump", drive on) costs 7 more bytes per leg, so in 100 bytes the checks would be metres
apart; the robot would push on until the next check, stop and start at every one, drive on if the
obstacle moves away, and never reach the check at all if its wheels stall against the obstacle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from create_vc.braking import braking_distance, stoppable_speed
from create_vc.errors import PlanningError
from create_vc.mission import Mission
from create_vc.plan_file import PlanFile
from create_vc.planner.trajectory import ArcSegment, LineSegment, Segment, TurnInPlace
from firmware_protocol import annotate, commands
from firmware_protocol.command_parser import CommandParser, UnknownOpcode
from firmware_protocol.models import Model, geometry
from firmware_protocol.opcodes import Opcode
from firmware_protocol.robot_spec import robot_spec

FloatArray = NDArray[np.float64]

#: Bytes a Create 1 script can hold (oi_facts.md §2.2, opcode 152).
SCRIPT_CAPACITY_BYTES = commands.MAX_SCRIPT_BYTES
#: Create 1 axle length (libcreate; oi_facts.md §6).
WHEEL_BASE_M = geometry(Model.CREATE1).wheel_base_m
#: Firmware limits of Drive (137).
MAX_WHEEL_SPEED_MPS = commands.MAX_WHEEL_SPEED_MM_S / 1000.0
MAX_RADIUS_M = commands.MAX_RADIUS_MM / 1000.0
#: Bytes per motion step: Drive (5) + one wait (3).
STEP_BYTES = 8
_DRIVE_BYTES = 5
_WAIT_TIME_BYTES = 2
#: Most grid points per segment in the staircase search.
_MAX_GRID = 601

BUMP_NOTE = (
    "a bump does NOT stop the script: while a wait runs the Create 1 ignores all input, so the robot "
    "keeps pushing (Wait Distance counts wheel turns, and wheels that slip keep counting); whether Safe "
    "mode's cliff and wheel-drop stops act during a wait is unconfirmed (the C1 spec says a waiting "
    "robot reacts to no input), so assume they do not: keep the robot away from drops and catch it by hand"
)
OPEN_LOOP_NOTE = (
    "open loop: the script assumes the robot starts exactly at the mission's start pose and heading; "
    "it has no localisation, so every start error and wheel slip carries through to the goal"
)


@dataclass(frozen=True)
class FirmwareModel:
    """What the compiler assumes about the robot's own speed control (per wheel, m/s²; tick in s).

    ``accel_mps2`` is the nominal rate: it places each final stop and predicts spin overshoot and
    step durations. ``decel_bound_mps2`` is the lowest deceleration the robot is assumed to reach:
    it places the step-downs, so a slower firmware can only brake earlier than needed, never later.
    ``tick_s`` is the firmware's update period: a wait notices its target up to one tick late.
    """

    accel_mps2: float = robot_spec(Model.CREATE1).wheel_accel_mps2
    decel_bound_mps2: float = 0.5
    tick_s: float = 0.015

    def __post_init__(self) -> None:
        if not (
            self.accel_mps2 > 0.0 and 0.0 < self.decel_bound_mps2 <= self.accel_mps2 and self.tick_s > 0.0
        ):
            raise ValueError("firmware model needs 0 < decel_bound <= accel and a positive tick")


@dataclass(frozen=True)
class ScriptOptions:
    """Choices of the compiler; the defaults suit a real Create 1."""

    firmware: FirmwareModel = field(default_factory=FirmwareModel)
    #: Each wheel's speed in a turn in place (m/s): slow keeps the stop overshoot small and predictable.
    spin_wheel_speed_mps: float = 0.05
    #: Wait this long (s, 0..25.5) after Play before moving, e.g. to unplug the cable and step back.
    start_delay_s: float = 0.0
    #: Start moving only when the robot's Play button is pressed (Wait Event 17).
    wait_for_play_button: bool = False
    capacity_bytes: int = SCRIPT_CAPACITY_BYTES
    #: Clearance (m) kept in reserve for the open-loop robot straying from the path: the steps obey
    #: the braking constraint with this much less clearance (at most half the clearance at any point).
    path_allowance_m: float = 0.03
    #: Spacing of the grid the speed steps are placed on (m).
    grid_step_m: float = 0.005


@dataclass(frozen=True)
class Step:
    """One step of the script: a Drive held until its wait completes (or a settle pause).

    ``kind``: drive (line or arc), spin (turn in place), stop (Drive 0 and an optional settle wait).
    ``speed_mps`` is the commanded mean velocity (for a spin: each wheel's speed); ``radius_mm`` the
    Drive radius (None straight). ``wait`` names the wait and ``wait_value`` its argument as sent (mm,
    degrees or tenths of a second). ``s_start_m``/``s_end_m`` is the stretch of the plan it covers.
    """

    kind: Literal["drive", "spin", "stop"]
    speed_mps: float
    radius_mm: int | None
    wait: Literal["distance", "angle", "time"] | None
    wait_value: int
    s_start_m: float
    s_end_m: float
    raw: bytes


@dataclass(frozen=True)
class Prediction:
    """The script replayed on the nominal firmware model: timeline (t, x, y, heading, v) and its summary."""

    samples: FloatArray
    duration_s: float
    end_pose: tuple[float, float, float]
    min_braking_margin_m: float  # least c(q) − d(v), bounded between ticks too (tick_margins)
    min_clearance_m: float
    margins: FloatArray = field(default_factory=lambda: np.zeros(0))  # tick_margins of the timeline


@dataclass(frozen=True)
class CompiledScript:
    """A compiled script: its body bytes (without the 152/len header), steps and predictions."""

    body: bytes
    steps: tuple[Step, ...]
    mission: Mission
    plan: PlanFile  # the plan compiled: the input, or its re-fit when the input did not fit
    start_pose: tuple[float, float, float]
    goal: tuple[float, float]
    plan_time_s: float  # the input plan's travel time
    compiled_plan_time_s: float  # the compiled plan's (differs from plan_time_s after a re-fit)
    predicted: Prediction
    slow_firmware: Prediction  # the same replay with the firmware at its slowest assumed rate
    notes: tuple[str, ...]
    refit_tolerance_m: float | None
    min_bytes_needed: int  # bytes the input plan needs at one step per segment
    braking_rounds: int = 1  # compile-predict rounds until the braking check passed (1: no speed caps)

    @property
    def size_bytes(self) -> int:
        return len(self.body)

    @property
    def time_cost_s(self) -> float:
        """Predicted script time minus the plan's travel time (the price of the staircase)."""
        return self.predicted.duration_s - self.plan_time_s

    def upload_bytes(self) -> bytes:
        """The Script (152) command that stores this script."""
        return commands.script(self.body)

    def annotated(self) -> list[tuple[int, bytes, str]]:
        """(offset in the body, command bytes, meaning) for every command, for printing."""
        out: list[tuple[int, bytes, str]] = []
        offset = 0
        for raw, text in annotate(Model.CREATE1, self.body):
            out.append((offset, raw, text))
            offset += len(raw)
        return out


# ----------------------------------------------------------------------------------- plan pieces


@dataclass(frozen=True)
class _Leg:
    """A run of drive segments between two rests: grid, envelope and per-segment index ranges."""

    segments: tuple[LineSegment | ArcSegment, ...]
    seg_index: tuple[int, ...]  # index of each segment in the plan's segment list
    s0_m: float  # plan path position at the leg's start
    s: FloatArray  # grid, leg-local (0 .. leg length)
    bounds: tuple[tuple[int, int], ...]  # inclusive grid index range of each segment
    envelope: FloatArray  # E(s)
    backward: FloatArray  # B(s)


def _signed_radius_m(seg: ArcSegment) -> float:
    return seg.radius_m if seg.sweep_rad >= 0.0 else -seg.radius_m


def _wheel_speed_cap(seg: LineSegment | ArcSegment) -> float:
    """Highest mean speed whose outer wheel stays within the firmware's 500 mm/s."""
    if isinstance(seg, LineSegment):
        return MAX_WHEEL_SPEED_MPS
    return MAX_WHEEL_SPEED_MPS / (1.0 + WHEEL_BASE_M / (2.0 * seg.radius_m))


def _plan_speed_on(samples: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Path position s (cumulative chord length) and speed v of every plan sample."""
    xy = samples[:, 1:3]
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))))
    return s, samples[:, 4]


def _interp_speed(s_query: FloatArray, s_samples: FloatArray, v_samples: FloatArray) -> FloatArray:
    # Between samples the plan accelerates uniformly, so v² is linear in s (profile.py).
    return np.sqrt(np.maximum(np.interp(s_query, s_samples, v_samples**2), 0.0))


def _backward_pass(s: FloatArray, envelope: FloatArray, decel_mps2: float) -> FloatArray:
    """B(s) = sqrt(min over s' ≥ s of E(s')² + 2·decel·(s' − s)): braking at ``decel`` stays under E."""
    key = envelope**2 + 2.0 * decel_mps2 * s
    tail_min = np.minimum.accumulate(key[::-1])[::-1]
    # min() with E itself: the subtraction of 2·decel·s can round a hair above E where E is tiny.
    return np.minimum(np.sqrt(np.maximum(tail_min - 2.0 * decel_mps2 * s, 0.0)), envelope)


def _limit_curve(
    mission: Mission,
    segs: Sequence[LineSegment | ArcSegment],
    pts: FloatArray,
    seg_of: NDArray[np.intp],
    grid_step_m: float,
    allowance_m: float = 0.0,
) -> FloatArray:
    """The mission's speed limit on the grid: d⁻¹(clearance), max_speed, √(a_lat·R) on arcs, wheel cap.

    ``allowance_m`` is taken off the clearance first (at most half of it, so the limit stays positive
    wherever the plan is free): room for the open-loop robot to stray from the planned path.
    """
    from create_vc.planner.workspace import Workspace

    robot = mission.robot
    ws = Workspace.from_mission(mission)
    # Clearance is 1-Lipschitz, so half a grid step below the sampled value bounds it between samples.
    c = ws.clearance(pts) - 0.5 * grid_step_m
    c = c - np.minimum(allowance_m, 0.5 * np.maximum(c, 0.0))
    lim = np.where(c > 0.0, stoppable_speed(c, robot.decel_mps2, robot.reaction_time_s), 0.0)
    lim = np.minimum(lim, robot.max_speed_mps)
    for k, seg in enumerate(segs):
        cap = _wheel_speed_cap(seg)
        if isinstance(seg, ArcSegment) and robot.max_lateral_accel_mps2 is not None:
            cap = min(cap, math.sqrt(robot.max_lateral_accel_mps2 * seg.radius_m))
        lim[seg_of == k] = np.minimum(lim[seg_of == k], cap)
    return lim


def _rest_ramp_envelope(s: FloatArray, v_plan: FloatArray, limit: FloatArray, mission: Mission) -> FloatArray:
    """E: the plan's speed, with the ramps from/to the leg's rest points replaced by the limit profile."""
    from create_vc.planner.profile import max_velocity_profile

    robot = mission.robot
    try:
        free = max_velocity_profile(
            s, limit, robot.accel_mps2, robot.decel_mps2, v_start=float(limit[0]), v_end=float(limit[-1])
        )
    except PlanningError:
        return v_plan.copy()
    envelope = v_plan.copy()
    tol = 0.005
    # The start ramp runs until the plan first reaches the free profile; the end ramp likewise from the end.
    reach = np.nonzero(v_plan >= free - tol)[0]
    if reach.size:
        first, last = int(reach[0]), int(reach[-1])
        envelope[:first] = free[:first]
        envelope[last + 1 :] = free[last + 1 :]
    else:  # the plan never reaches the free profile (a short leg): the whole leg is a ramp
        envelope = free.copy()
    return np.maximum(envelope, 0.0)


#: Safety kept below the predicted clearance when a speed is capped after a failed braking check (m).
_CAP_MARGIN_M = 0.01
#: A cap learnt at path position s also applies this far (m) either side: the robot's own path position
#: (its Wait Distance count) runs a few millimetres off the plan's after a few steps.
_CAP_WINDOW_M = 0.03
#: Compile-predict rounds before a plan whose predicted path keeps failing the braking check is refused.
_MAX_SAFETY_ROUNDS = 8


@dataclass(frozen=True)
class _Caps:
    """Speed caps along the plan's path position: at s, speed ≤ min of the caps within the window."""

    s_m: FloatArray  # sorted
    speed_mps: FloatArray

    def at(self, s_query: FloatArray) -> FloatArray:
        lo = np.searchsorted(self.s_m, s_query - _CAP_WINDOW_M, side="left")
        hi = np.searchsorted(self.s_m, s_query + _CAP_WINDOW_M, side="right")
        out = np.full(s_query.shape, np.inf)
        for k in np.nonzero(hi > lo)[0]:
            out[k] = float(np.min(self.speed_mps[lo[k] : hi[k]]))
        return out

    def merged(self, other: _Caps) -> _Caps:
        s = np.concatenate((self.s_m, other.s_m))
        v = np.concatenate((self.speed_mps, other.speed_mps))
        order = np.argsort(s, kind="stable")
        return _Caps(s[order], v[order])


def _caps_from(predicted: Prediction, mission: Mission, s_offset_m: float) -> _Caps:
    """Caps from a prediction: at each predicted pose, the speed whose braking distance fits there.

    The predicted pose at the robot's travelled distance s (plus ``s_offset_m``, the plan's s where the
    driving starts) has clearance c; the speed at s is capped at d⁻¹(c − ℓ/2 − _CAP_MARGIN_M), ℓ the
    tick's travel, so the next prediction passes tick_margins there if the path stays put.
    """
    from create_vc.planner.workspace import Workspace

    rows = predicted.samples
    step = np.hypot(*np.diff(rows[:, 1:3], axis=0).T)
    s = s_offset_m + np.concatenate(([0.0], np.cumsum(step)))
    c = Workspace.from_mission(mission).clearance(rows[:, 1:3])
    half_tick = 0.5 * np.concatenate((step, [0.0]))
    robot = mission.robot
    speed = stoppable_speed(c - half_tick - _CAP_MARGIN_M, robot.decel_mps2, robot.reaction_time_s)
    return _Caps(s, np.asarray(speed, dtype=float))


def _build_leg(
    plan: PlanFile,
    items: list[tuple[int, LineSegment | ArcSegment]],
    plan_s0: Mapping[int, float],
    s_samples: FloatArray,
    v_samples: FloatArray,
    options: ScriptOptions,
    caps: _Caps | None = None,
) -> _Leg:
    """Grid one leg and compute its envelope E and backward pass B (``plan_s0``: plan s of each segment).

    ``caps`` are the speed caps learnt from earlier predictions (``_caps_from``): E is lowered to them.
    """
    segs = tuple(seg for _, seg in items)
    s_parts: list[FloatArray] = []
    q_parts: list[FloatArray] = []  # the same points as positions along the plan's own s
    p_parts: list[FloatArray] = []
    seg_of_parts: list[NDArray[np.intp]] = []
    bounds: list[tuple[int, int]] = []
    offset = 0.0
    count = 0
    for k, (i, seg) in enumerate(items):
        # At most _MAX_GRID points per segment keeps the exact search's n×n tables small.
        n = min(_MAX_GRID, max(2, math.ceil(seg.length_m / options.grid_step_m) + 1))
        local = np.linspace(0.0, seg.length_m, n)
        # Segment k shares its first grid point with the end of segment k-1 (a junction belongs to both).
        start_index = count - 1 if k else 0
        if k:
            local = local[1:]
        s_parts.append(offset + local)
        q_parts.append(plan_s0[i] + local)
        p_parts.append(seg.point_at(local))
        seg_of_parts.append(np.full(local.size, k, dtype=np.intp))
        count += local.size
        bounds.append((start_index, count - 1))
        offset += seg.length_m
    s = np.concatenate(s_parts)
    pts = np.concatenate(p_parts)
    seg_of = np.concatenate(seg_of_parts)
    q = np.concatenate(q_parts)
    v_plan = _interp_speed(q, s_samples, v_samples)
    h = float(np.max(np.diff(s)))
    limit = _limit_curve(plan.mission, segs, pts, seg_of, h, options.path_allowance_m)
    envelope = np.minimum(_rest_ramp_envelope(s, v_plan, limit, plan.mission), limit)
    # Hard firmware caps apply everywhere (a junction takes the lower cap of its two segments).
    for k, seg in enumerate(segs):
        a, b = bounds[k]
        envelope[a : b + 1] = np.minimum(envelope[a : b + 1], _wheel_speed_cap(seg))
    if caps is not None:
        envelope = np.minimum(envelope, caps.at(q))
    backward = _backward_pass(s, envelope, options.firmware.decel_bound_mps2)
    return _Leg(segs, tuple(i for i, _ in items), plan_s0[items[0][0]], s, tuple(bounds), envelope, backward)


# ------------------------------------------------------------------------------- staircase search


@dataclass(frozen=True)
class _Stair:
    """Best staircase of one segment for each step count: times[k-1] and breakpoints (grid indices)."""

    times: tuple[float, ...]
    cuts: tuple[tuple[int, ...], ...]
    speeds: tuple[tuple[float, ...], ...]


def _floor_mm(speed_mps: FloatArray) -> FloatArray:
    """Round speeds down to whole mm/s, the Drive command's unit (never upward)."""
    return np.floor(np.asarray(speed_mps) * 1000.0 + 1e-9) / 1000.0


def _staircase(s: FloatArray, backward: FloatArray, max_steps: int) -> _Stair:
    """Exact min-time staircase under B on grid points s (k = 1..max_steps steps)."""
    n = s.size
    cost = np.full((n, n), np.inf)
    speed = np.zeros((n, n))
    for i in range(n - 1):
        u = _floor_mm(np.minimum.accumulate(backward[i:]))[1:]
        speed[i, i + 1 :] = u
        with np.errstate(divide="ignore"):
            cost[i, i + 1 :] = np.where(u > 0.0, (s[i + 1 :] - s[i]) / np.where(u > 0.0, u, 1.0), np.inf)
    dp = np.full(n, np.inf)
    dp[0] = 0.0
    parents: list[NDArray[np.intp]] = []
    times: list[float] = []
    cuts: list[tuple[int, ...]] = []
    speeds: list[tuple[float, ...]] = []
    for _ in range(min(max_steps, n - 1)):  # n grid points hold at most n - 1 steps
        total = dp[:, None] + cost
        arg = np.argmin(total, axis=0)
        dp = total[arg, np.arange(n)]
        parents.append(arg)
        times.append(float(dp[-1]))
        # Reconstruct the path for this step count.
        j, path = n - 1, [n - 1]
        for parent in reversed(parents):
            j = int(parent[j])
            path.append(j)
        path.reverse()
        cuts.append(tuple(path))
        speeds.append(tuple(float(speed[a, b]) for a, b in zip(path[:-1], path[1:], strict=True)))
    return _Stair(tuple(times), tuple(cuts), tuple(speeds))


def _allocate(stairs: Sequence[_Stair], budget_steps: int) -> list[int] | None:
    """Steps per segment (≥ 1 each, total ≤ budget) minimising the summed time; None if it cannot fit."""
    n = len(stairs)
    if n > budget_steps:
        return None
    inf = math.inf
    # best[j][k]: least time of the first j segments using exactly k steps.
    best = [[inf] * (budget_steps + 1) for _ in range(n + 1)]
    choice = [[0] * (budget_steps + 1) for _ in range(n + 1)]
    best[0][0] = 0.0
    for j, stair in enumerate(stairs):
        for k in range(budget_steps + 1):
            if best[j][k] == inf:
                continue
            for m, t in enumerate(stair.times, start=1):
                if k + m > budget_steps:
                    break
                if best[j][k] + t < best[j + 1][k + m] - 1e-9:
                    best[j + 1][k + m] = best[j][k] + t
                    choice[j + 1][k + m] = m
    k_best = min(range(budget_steps + 1), key=lambda k: (best[n][k], k))
    if best[n][k_best] == inf:
        return None
    out = [0] * n
    k = k_best
    for j in range(n, 0, -1):
        out[j - 1] = choice[j][k]
        k -= out[j - 1]
    return out


# ------------------------------------------------------------------------------------ the compiler


def _spin_overshoot_rad(wheel_speed_mps: float, fw: FirmwareModel) -> float:
    """Heading still turned after the wait ends: half a tick at full rate plus each wheel's stop ramp."""
    rate = 2.0 * wheel_speed_mps / WHEEL_BASE_M
    stop_travel = wheel_speed_mps**2 / (2.0 * fw.accel_mps2)
    return rate * 0.5 * fw.tick_s + 2.0 * stop_travel / WHEEL_BASE_M


def _settle_tenths(speed_mps: float, fw: FirmwareModel) -> int:
    """Wait Time (tenths) for the wheels to stop from ``speed_mps`` at the slowest assumed rate."""
    return max(1, math.ceil((speed_mps / fw.decel_bound_mps2 + 2.0 * fw.tick_s) * 10.0 - 1e-9))


def _header(options: ScriptOptions) -> bytes:
    out = commands.safe()  # Drive does nothing in Passive: the script puts the robot in Safe itself
    if options.wait_for_play_button:
        out += commands.wait_event(int(commands.WaitEvent.PLAY_BUTTON))
    if options.start_delay_s > 0.0:
        tenths = round(options.start_delay_s * 10.0)
        if not 0 < tenths <= 255:
            raise PlanningError(f"start delay {options.start_delay_s} s: must be at most 25.5 s")
        out += commands.wait_time(tenths)
    return out


def _start_pose(plan: PlanFile) -> tuple[float, float, float]:
    first = plan.segments[0]
    if isinstance(first, TurnInPlace):
        heading = first.start_heading_rad
    elif plan.mission.start.heading_rad is not None:
        heading = plan.mission.start.heading_rad
    else:
        heading = float(first.heading_at(0.0)[0])
    return (plan.mission.start.x_m, plan.mission.start.y_m, heading)


def _check_geometry(plan: PlanFile) -> None:
    for i, seg in enumerate(plan.segments):
        if isinstance(seg, ArcSegment) and seg.radius_m > MAX_RADIUS_M:
            raise PlanningError(
                f"{plan.source}: segments[{i}]: arc radius {seg.radius_m:.3f} m exceeds the Create's Drive "
                f"radius limit of {MAX_RADIUS_M:g} m; a script cannot drive it (use create-vc run)"
            )
        if seg.length_m > 32.767:
            raise PlanningError(f"{plan.source}: segments[{i}]: longer than Wait Distance's 32.767 m")


# A plan piece as the compiler sees it: (index in plan.segments, segment). A turn with sweep 0 is a
# rest only (a turn too small for Wait Angle's 1°, or dropped to fit): the legs still stop there.
_Piece = tuple[int, Segment]


def _select_segments(plan: PlanFile) -> list[_Piece]:
    """The plan's pieces; a turn too small for Wait Angle's 1° resolution becomes a rest only."""
    kept: list[_Piece] = []
    for i, seg in enumerate(plan.segments):
        if isinstance(seg, TurnInPlace) and abs(math.degrees(seg.sweep_rad)) < 0.5:
            seg = TurnInPlace(seg.at, seg.start_heading_rad, 0.0)
        kept.append((i, seg))
    return kept


_Item = list[tuple[int, LineSegment | ArcSegment]] | TurnInPlace


def _items_of(pieces: Sequence[_Piece]) -> list[_Item]:
    """Legs (maximal runs of drive segments) and turns, in order."""
    items: list[_Item] = []
    for i, seg in pieces:
        if isinstance(seg, TurnInPlace):
            items.append(seg)
        elif items and isinstance(items[-1], list):
            items[-1].append((i, seg))
        else:
            items.append([(i, seg)])
    return items


def _fixed_bytes(items: Sequence[_Item], header: bytes) -> tuple[int, int]:
    """(bytes outside the drive steps, number of drive segments) of a script for these items."""
    fixed = len(header)
    drive_count = 0
    for k, item in enumerate(items):
        if isinstance(item, TurnInPlace):
            if item.sweep_rad != 0.0:
                fixed += STEP_BYTES + _DRIVE_BYTES + _WAIT_TIME_BYTES  # spin, then stop and settle
            continue
        drive_count += len(item)
        fixed += _DRIVE_BYTES  # the leg's stop
        if k < len(items) - 1:
            fixed += _WAIT_TIME_BYTES  # settle before what follows the rest
    return fixed, drive_count


class _DoesNotFit(Exception):
    """The plan's geometry needs more script bytes than the capacity, even at one step per segment."""

    def __init__(self, needed: int) -> None:
        super().__init__(needed)
        self.needed = needed


class _Unsafe(Exception):
    """The script fits, but its predicted path keeps failing the braking check c(q) ≥ d(v)."""

    def __init__(self, margin_m: float, needed: int) -> None:
        super().__init__(margin_m, needed)
        self.margin_m = margin_m
        self.needed = needed


#: Douglas-Peucker tolerances (m) tried, finest first, when a plan's geometry has too many pieces.
REFIT_TOLERANCES_M = (0.05, 0.08, 0.12, 0.17, 0.25, 0.35, 0.5, 0.7, 1.0)


def compile_plan(plan: PlanFile, options: ScriptOptions | None = None) -> CompiledScript:
    """Compile a loaded plan into a Create 1 script; PlanningError (exit 2) if no safe script fits.

    If the plan's geometry has too many pieces for 100 bytes (each line or arc costs at least one
    8-byte step), its corner polyline is simplified with growing tolerance (chords kept in free
    space), re-filleted, re-profiled and re-certified by the planner's own rules
    (create_vc.planner.trajectory), and the finest such re-fit that fits is compiled; the result says so.
    Every script returned keeps c(q) ≥ d(v) over its predicted motion (the braking check in the
    module docstring). Raises PlanningError for a Create 2 mission (it has no scripts), an arc above
    the 2 m Drive radius, or when no safe script fits (the message says by how many bytes the plan is
    over and what its coarsest certified re-fit would need).
    """
    options = options or ScriptOptions()
    if plan.mission.robot.model != "create1":
        raise PlanningError(
            f"{plan.source}: robot.model is {plan.mission.robot.model}: only the Create 1 stores OI scripts; "
            "drive a Create 2 with `create-vc run`"
        )
    over: list[tuple[int, str]] = []  # (bytes needed, what) of each safe approximation that does not fit
    unsafe: list[float] = []  # predicted braking margins of the scripts that fit but fail the check
    try:
        return _compile_fitting(plan, options, plan.travel_time_s, None)
    except _DoesNotFit as error:
        needed = error.needed
    except _Unsafe as error:
        needed = error.needed
        unsafe.append(error.margin_m)
    why = "unsafe" if unsafe else "too big"
    for tolerance in REFIT_TOLERANCES_M:
        refit = refit_plan(plan, tolerance)
        if refit is None:
            continue
        try:
            return _compile_fitting(
                refit, options, plan.travel_time_s, (tolerance, len(plan.segments), needed, why)
            )
        except _DoesNotFit as error:
            over.append(
                (
                    error.needed,
                    f"route simplified to {tolerance * 100:.0f} cm: {len(refit.segments)} pieces, "
                    f"plan time {refit.travel_time_s:.1f} s instead of {plan.travel_time_s:.1f} s",
                )
            )
        except _Unsafe as error:
            unsafe.append(error.margin_m)
    cap = options.capacity_bytes
    parts = [f"{plan.source}: no safe script fits the Create 1's {cap} bytes"]
    if needed > cap:
        parts.append(f"the plan needs at least {needed} bytes (over by {needed - cap})")
    if over:
        # The coarsest safe approximation: the certified re-fit needing the fewest bytes.
        least, what = min(over, key=lambda item: item[0])
        parts.append(f"its coarsest safe approximation ({what}) needs {least} bytes (over by {least - cap})")
    if unsafe:
        best = max(unsafe)
        parts.append(
            "the scripts that fit miss the braking constraint on their predicted path "
            + (f"(margin {best * 100:.1f} cm)" if math.isfinite(best) else "(no safe speed left somewhere)")
        )
    raise PlanningError("; ".join(parts) + "; use `create-vc run` or a simpler mission")


def _corner_polyline(plan: PlanFile) -> FloatArray:
    """The plan's route before filleting: start, the corner of every arc (its tangents' crossing), goal."""
    pts: list[tuple[float, float]] = [(plan.mission.start.x_m, plan.mission.start.y_m)]
    for seg in plan.segments:
        if isinstance(seg, ArcSegment):
            half = 0.5 * seg.sweep_rad
            mid = seg.start_angle_rad + half
            dist = seg.radius_m / max(math.cos(half), 1e-6)
            pts.append((seg.center[0] + dist * math.cos(mid), seg.center[1] + dist * math.sin(mid)))
        elif isinstance(seg, TurnInPlace) and math.dist(pts[-1], seg.at) > 1e-6:
            pts.append(seg.at)  # a stop-and-turn corner is a vertex itself
    pts.append((plan.mission.goal.x_m, plan.mission.goal.y_m))
    return np.asarray(pts, dtype=float)


def refit_plan(plan: PlanFile, tolerance_m: float) -> PlanFile | None:
    """The plan with its route simplified to ``tolerance_m``, rebuilt and certified; None if that fails."""
    from create_vc.planner.trajectory import build_trajectory, certify, simplify_polyline
    from create_vc.planner.workspace import Workspace

    mission = plan.mission
    ws = Workspace.from_mission(mission)
    poly = simplify_polyline(_corner_polyline(plan), ws, tolerance_m)
    try:
        tr = build_trajectory(poly, ws, mission.robot, mission.start.heading_rad, mission.goal.heading_rad)
    except PlanningError:
        return None
    certificate = certify(tr, ws, mission.robot)
    if not certificate.ok:
        return None
    samples = tr.sample(0.05)
    return PlanFile(
        mission=mission,
        segments=tr.segments,
        samples=samples,
        travel_time_s=tr.travel_time_s,
        length_m=tr.length_m,
        max_speed_mps=tr.max_speed_mps,
        mean_speed_mps=tr.mean_speed_mps,
        route=tuple((float(x), float(y)) for x, y in poly),
        certificate=certificate.to_dict(),
        raw={},
        source=plan.source,
    )


def _compile_fitting(
    plan: PlanFile,
    options: ScriptOptions,
    original_time_s: float,
    refit: tuple[float, int, int, str] | None,
) -> CompiledScript:
    """Compile ``plan`` as it is; _DoesNotFit if even one step per segment exceeds the capacity."""
    fw = options.firmware
    _check_geometry(plan)
    header = _header(options)
    items = _items_of(_select_segments(plan))
    fixed, drive_count = _fixed_bytes(items, header)
    min_needed = fixed + STEP_BYTES * drive_count
    if min_needed > options.capacity_bytes:
        raise _DoesNotFit(min_needed)
    if drive_count == 0:
        raise PlanningError(f"{plan.source}: the plan has no driving segment")
    budget_steps = (options.capacity_bytes - fixed) // STEP_BYTES

    s_samples, v_samples = _plan_speed_on(plan.samples)
    plan_s0: dict[int, float] = {}
    acc = 0.0
    for i, seg in enumerate(plan.segments):
        plan_s0[i] = acc
        acc += seg.length_m
    start = _start_pose(plan)
    # Compile, predict, and where the predicted path breaks c(q) ≥ d(v) (it strays from the plan by
    # more than path_allowance_m, e.g. after an arc's tick-quantised heading error on a long line),
    # cap the speed there from the predicted clearance and compile again; caps only ever tighten.
    caps: _Caps | None = None
    predicted: Prediction | None = None
    rounds = 0
    for _ in range(_MAX_SAFETY_ROUNDS):
        rounds += 1
        try:
            steps = _compile_steps(
                plan, items, header, plan_s0, s_samples, v_samples, options, budget_steps, drive_count, caps
            )
        except _Unsafe:  # the caps left no speed at some point: report the last prediction's margin
            margin = predicted.min_braking_margin_m if predicted is not None else -math.inf
            raise _Unsafe(margin, min_needed) from None
        body = header + b"".join(st.raw for st in steps)
        commands.script(body)  # validates: whole Create 1 commands, at most 100 bytes
        predicted = predict(body, start, plan.mission, fw)
        if predicted.min_braking_margin_m >= 0.0:
            break
        learnt = _caps_from(predicted, plan.mission, 0.0)
        caps = learnt if caps is None else caps.merged(learnt)
    else:
        assert predicted is not None
        raise _Unsafe(predicted.min_braking_margin_m, min_needed)
    slow = predict(
        body, start, plan.mission, FirmwareModel(fw.decel_bound_mps2, fw.decel_bound_mps2, fw.tick_s)
    )
    notes = [OPEN_LOOP_NOTE, BUMP_NOTE]
    if refit is not None:
        tolerance, n_before, bytes_before, why = refit
        reason = (
            f"the plan's {n_before} pieces need {bytes_before} bytes"
            if why == "too big"
            else "the plan's own script failed the braking check on its predicted path"
        )
        notes.insert(
            0,
            (
                f"{reason}; compiled a re-fit instead: route "
                f"simplified to {tolerance * 100:.0f} cm, {len(plan.segments)} pieces, "
                f"re-profiled and certified "
                f"(plan time {original_time_s:.2f} s -> {plan.travel_time_s:.2f} s)"
            ),
        )
    return CompiledScript(
        body=body,
        steps=tuple(steps),
        mission=plan.mission,
        plan=plan,
        start_pose=start,
        goal=(plan.mission.goal.x_m, plan.mission.goal.y_m),
        plan_time_s=original_time_s,
        compiled_plan_time_s=plan.travel_time_s,
        predicted=predicted,
        slow_firmware=slow,
        notes=tuple(notes),
        refit_tolerance_m=None if refit is None else refit[0],
        min_bytes_needed=min_needed if refit is None else refit[2],
        braking_rounds=rounds,
    )


def _compile_steps(
    plan: PlanFile,
    items: Sequence[_Item],
    header: bytes,
    plan_s0: Mapping[int, float],
    s_samples: FloatArray,
    v_samples: FloatArray,
    options: ScriptOptions,
    budget_steps: int,
    drive_count: int,
    caps: _Caps | None,
) -> list[Step]:
    """The script's steps: envelopes (under ``caps``), staircases, their allocation, then turn refinement."""
    fw = options.firmware
    legs: list[_Leg | TurnInPlace] = [
        item
        if isinstance(item, TurnInPlace)
        else _build_leg(plan, item, plan_s0, s_samples, v_samples, options, caps)
        for item in items
    ]
    max_per_seg = max(1, budget_steps - drive_count + 1)
    stairs = [
        _staircase(leg.s[a : b + 1] - leg.s[a], leg.backward[a : b + 1], max_per_seg)
        for leg in legs
        if isinstance(leg, _Leg)
        for a, b in leg.bounds
    ]
    allocation = _allocate(stairs, budget_steps)
    if allocation is None:  # only when a cap or the envelope leaves no positive speed somewhere
        raise _Unsafe(-math.inf, len(header) + STEP_BYTES * drive_count)

    steps: list[Step] = []
    k_seg = 0
    for n, leg in enumerate(legs):
        if isinstance(leg, TurnInPlace):
            steps.extend(_spin_steps(leg, options))
            continue
        leg_steps = _leg_steps(leg, stairs, allocation, k_seg, fw)
        k_seg += len(leg.bounds)
        if n < len(legs) - 1:  # something follows this rest: let the wheels stop first
            top = max(st.speed_mps for st in leg_steps)
            tenths = _settle_tenths(top, fw)
            stop = leg_steps[-1]
            leg_steps[-1] = Step(
                "stop",
                0.0,
                None,
                "time",
                tenths,
                stop.s_start_m,
                stop.s_end_m,
                stop.raw + commands.wait_time(tenths),
            )
        steps.extend(leg_steps)
    return _refine_turns(steps, header, plan, fw)


def _spin_steps(turn: TurnInPlace, options: ScriptOptions) -> list[Step]:
    """Spin at the chosen wheel speed until the compensated angle, then stop and settle."""
    if turn.sweep_rad == 0.0:
        return []
    fw = options.firmware
    v_mm = round(options.spin_wheel_speed_mps * 1000.0)
    target = abs(turn.sweep_rad) - _spin_overshoot_rad(v_mm / 1000.0, fw)
    deg = max(0, round(math.degrees(target)))
    ccw = turn.sweep_rad > 0.0
    signed_deg = deg if ccw else -deg
    spin_raw = commands.spin(v_mm, clockwise=not ccw) + commands.wait_angle(signed_deg)
    tenths = _settle_tenths(v_mm / 1000.0, fw)
    stop_raw = commands.drive_straight(0) + commands.wait_time(tenths)
    radius = commands.RADIUS_SPIN_CCW if ccw else commands.RADIUS_SPIN_CW
    return [
        Step("spin", v_mm / 1000.0, radius, "angle", signed_deg, math.nan, math.nan, spin_raw),
        Step("stop", 0.0, None, "time", tenths, math.nan, math.nan, stop_raw),
    ]


def _transition_lead_m(
    before: tuple[float, int | None, float, float],
    after: tuple[float, int | None, float, float],
    fw: FirmwareModel,
) -> float:
    """How early (m) to command a change of radius: half the distance the wheels take to reach it.

    The wheels ramp to the new speeds at the firmware's rate, so the curvature changes over a stretch
    rather than at a point; starting the change half that stretch early centres it on the planned
    junction and keeps the heading after an arc right (a symmetric ramp in, a symmetric ramp out).
    """
    if before[1] == after[1]:
        return 0.0
    lb, rb = _drive_targets(round(before[0] * 1000.0), before[1] if before[1] is not None else 32767)
    la, ra = _drive_targets(round(after[0] * 1000.0), after[1] if after[1] is not None else 32767)
    ramp_s = max(abs(la - lb), abs(ra - rb)) / fw.accel_mps2
    return 0.5 * ramp_s * 0.5 * (before[0] + after[0])


def _leg_steps(
    leg: _Leg, stairs: Sequence[_Stair], allocation: Sequence[int], k0: int, fw: FirmwareModel
) -> list[Step]:
    """Drive steps of one leg from the allocated staircases (equal commands merged), then its stop."""
    pieces: list[tuple[float, int | None, float, float]] = []  # speed, radius_mm, s0, s1 (leg-local)
    for j, (seg, (a, _b)) in enumerate(zip(leg.segments, leg.bounds, strict=True)):
        stair = stairs[k0 + j]
        m = allocation[k0 + j]
        cuts, speeds = stair.cuts[m - 1], stair.speeds[m - 1]
        radius = None if isinstance(seg, LineSegment) else round(_signed_radius_m(seg) * 1000.0)
        for c0, c1, u in zip(cuts[:-1], cuts[1:], speeds, strict=True):
            s0, s1 = float(leg.s[a + c0]), float(leg.s[a + c1])
            if pieces and pieces[-1][0] == u and pieces[-1][1] == radius:
                pieces[-1] = (u, radius, pieces[-1][2], s1)
            else:
                pieces.append((u, radius, s0, s1))
    out: list[Step] = []
    overshoot = 0.0  # how far (m) the previous wait is expected to end past its step's end
    lead = [0.0] + [_transition_lead_m(pieces[k - 1], pieces[k], fw) for k in range(1, len(pieces))] + [0.0]
    for idx, (u, radius, s0, s1) in enumerate(pieces):
        u_mm = int(round(u * 1000.0))
        # A wait notices its target at the next firmware tick: about half a tick of travel late.
        late = 0.5 * u * fw.tick_s
        # The last step commands the stop early enough that coasting at the nominal rate ends at the rest.
        coast = u * u / (2.0 * fw.accel_mps2) if idx == len(pieces) - 1 else 0.0
        # Each change of curvature is commanded early by its lead, so the ramping wheels centre on it.
        goal_m = (s1 - s0) - overshoot - coast + lead[idx] - lead[idx + 1]  # travel wanted during this wait
        wait_mm = max(0, round((goal_m - late) * 1000.0))
        overshoot = wait_mm / 1000.0 + late - goal_m
        drive_raw = commands.drive(u_mm, radius if radius is not None else commands.RADIUS_STRAIGHT)
        out.append(
            Step(
                "drive",
                u_mm / 1000.0,
                radius,
                "distance",
                wait_mm,
                leg.s0_m + s0,
                leg.s0_m + s1,
                drive_raw + commands.wait_distance(wait_mm),
            )
        )
    end = out[-1].s_end_m
    out.append(Step("stop", 0.0, None, None, 0, end, end, commands.drive_straight(0)))
    return out


# ------------------------------------------------------------------------------------- prediction


def _drive_targets(velocity_mm_s: int, radius_mm: int) -> tuple[float, float]:
    """Wheel speed targets (left, right) m/s of a Drive command (oi_facts.md §2.2)."""
    v = velocity_mm_s / 1000.0
    if radius_mm in (-32768, 32767):
        left, right = v, v
    elif radius_mm == -1:
        left, right = v, -v
    elif radius_mm == 1:
        left, right = -v, v
    else:
        r = radius_mm / 1000.0
        left, right = v * (r - WHEEL_BASE_M / 2.0) / r, v * (r + WHEEL_BASE_M / 2.0) / r
    lim = MAX_WHEEL_SPEED_MPS
    return max(-lim, min(lim, left)), max(-lim, min(lim, right))


class _Engine:
    """The firmware model the compiler predicts with: wheels slew at ``accel`` per 15 ms tick, waits tick.

    It mirrors the simulator (create_vc.sim.physics and firmware): each tick the wheel speeds move
    toward their targets, the body moves on the exact arc of the mean wheel travel, and a wait is
    checked after the motion, so it ends on the first tick at or past its target.
    """

    def __init__(
        self, start: tuple[float, float, float], firmware: FirmwareModel, record: bool = True
    ) -> None:
        self.dt = firmware.tick_s
        self.dv = firmware.accel_mps2 * firmware.tick_s
        self.x, self.y, self.th = start
        self.left = self.right = self.target_left = self.target_right = 0.0
        self.t = 0.0
        self.rows: list[tuple[float, float, float, float, float]] | None = (
            [(0.0, self.x, self.y, self.th, 0.0)] if record else None
        )

    def copy(self) -> _Engine:
        other = object.__new__(_Engine)
        other.__dict__.update(self.__dict__)
        other.rows = None
        return other

    def tick(self) -> tuple[float, float]:
        """Advance one tick; (distance, heading change) moved."""
        old_l, old_r = self.left, self.right
        dv = self.dv
        tl, tr = self.target_left, self.target_right
        self.left = tl if abs(tl - old_l) <= dv else old_l + math.copysign(dv, tl - old_l)
        self.right = tr if abs(tr - old_r) <= dv else old_r + math.copysign(dv, tr - old_r)
        dl, dr = 0.5 * (old_l + self.left) * self.dt, 0.5 * (old_r + self.right) * self.dt
        d, dth = 0.5 * (dl + dr), (dr - dl) / WHEEL_BASE_M
        self.x += d * math.cos(self.th + 0.5 * dth)
        self.y += d * math.sin(self.th + 0.5 * dth)
        self.th += dth
        self.t += self.dt
        if self.rows is not None:
            self.rows.append((self.t, self.x, self.y, self.th, 0.5 * (self.left + self.right)))
        return d, dth

    def command(self, opcode: int, data: bytes, max_time_s: float = 600.0) -> float:
        """Run one command; returns the distance (m) moved while it ran (waits only)."""
        moved = 0.0
        if opcode == Opcode.DRIVE:
            v = int.from_bytes(data[0:2], "big", signed=True)
            r = int.from_bytes(data[2:4], "big", signed=True)
            self.target_left, self.target_right = _drive_targets(v, r)
        elif opcode == Opcode.DRIVE_DIRECT:
            self.target_right = int.from_bytes(data[0:2], "big", signed=True) / 1000.0
            self.target_left = int.from_bytes(data[2:4], "big", signed=True) / 1000.0
        elif opcode == Opcode.WAIT_DISTANCE:
            target = abs(int.from_bytes(data, "big", signed=True)) / 1000.0
            while abs(moved) < target - 1e-12 and self.t < max_time_s:
                moved += self.tick()[0]
        elif opcode == Opcode.WAIT_ANGLE:
            target = abs(math.radians(int.from_bytes(data, "big", signed=True)))
            turned = 0.0
            while abs(turned) < target - 1e-12 and self.t < max_time_s:
                d, dth = self.tick()
                moved += d
                turned += dth
        elif opcode == Opcode.WAIT_TIME:
            end = self.t + data[0] / 10.0
            while self.t < end - 1e-9:
                moved += self.tick()[0]
        # Safe, Wait Event and the rest do not move the robot in this model.
        return moved

    def run(self, raw: bytes) -> float:
        moved = 0.0
        for cmd in CommandParser(Model.CREATE1).feed(raw):
            if not isinstance(cmd, UnknownOpcode):
                moved += self.command(cmd.opcode, cmd.data)
        return moved

    def settle(self, max_time_s: float = 5.0) -> float:
        """Tick until both wheels have reached their targets; the distance moved meanwhile."""
        moved = 0.0
        end = self.t + max_time_s
        while (self.left != self.target_left or self.right != self.target_right) and self.t < end:
            moved += self.tick()[0]
        return moved


def predict(
    body: bytes,
    start: tuple[float, float, float],
    mission: Mission,
    firmware: FirmwareModel,
    max_time_s: float = 600.0,
) -> Prediction:
    """Replay a script on the firmware model (``_Engine``) from ``start``.

    Returns the timeline, its duration (until the wheels rest after the last command) and the least
    braking margin c(q) − d(v) and clearance along it, from the mission's workspace.
    """
    from create_vc.planner.workspace import Workspace

    engine = _Engine(start, firmware)
    for cmd in CommandParser(Model.CREATE1).feed(body):
        if not isinstance(cmd, UnknownOpcode):
            engine.command(cmd.opcode, cmd.data, max_time_s)
    if engine.target_left == 0.0 and engine.target_right == 0.0:
        engine.settle()
    assert engine.rows is not None
    samples = np.array(engine.rows, dtype=float)
    ws = Workspace.from_mission(mission)
    clearance = ws.clearance(samples[:, 1:3])
    margin = tick_margins(samples, clearance, mission)
    th = engine.th
    return Prediction(
        samples=samples,
        duration_s=engine.t,
        end_pose=(engine.x, engine.y, math.atan2(math.sin(th), math.cos(th))),
        min_braking_margin_m=float(np.min(margin)),
        min_clearance_m=float(np.min(clearance)),
        margins=margin,
    )


def tick_margins(samples: FloatArray, clearance: FloatArray, mission: Mission) -> FloatArray:
    """A lower bound of c(q) − d(v) over each tick of a timeline (t, x, y, heading, v) and at its start.

    Between two ticks the robot moves at most the tick's travel ℓ along its arc, so every point is
    within ℓ/2 of an end and, clearance being 1-Lipschitz, has c ≥ min(c_i, c_i+1) − ℓ/2; the wheel
    speeds slew linearly, so d(v) ≤ max(d_i, d_i+1). Entry k bounds the tick ending at sample k.
    """
    robot = mission.robot
    d = braking_distance(np.maximum(samples[:, 4], 0.0), robot.decel_mps2, robot.reaction_time_s)
    if samples.shape[0] < 2:
        return clearance - d
    travel = np.hypot(*np.diff(samples[:, 1:3], axis=0).T)
    # The chord underestimates the arc a hair on a turning tick; the mean wheel travel bounds it.
    mean_speed = 0.5 * (np.abs(samples[1:, 4]) + np.abs(samples[:-1, 4]))
    arc = np.maximum(travel, mean_speed * np.diff(samples[:, 0]))
    between = np.minimum(clearance[1:], clearance[:-1]) - 0.5 * arc - np.maximum(d[1:], d[:-1])
    return np.concatenate(([clearance[0] - d[0]], between))


# ------------------------------------------------------------------------------------- refinement

#: How far (mm or degrees) the refinement may move a turning step's wait from its analytic value.
_REFINE_SPAN = 60


def _step_bytes(step: Step) -> bytes:
    """The command bytes of a step from its fields (its Drive, then its wait)."""
    if step.kind == "spin":
        drive = commands.spin(
            round(step.speed_mps * 1000.0), clockwise=step.radius_mm == commands.RADIUS_SPIN_CW
        )
    else:
        radius = step.radius_mm if step.radius_mm is not None else commands.RADIUS_STRAIGHT
        drive = commands.drive(round(step.speed_mps * 1000.0), radius)
    if step.wait == "distance":
        return drive + commands.wait_distance(step.wait_value)
    if step.wait == "angle":
        return drive + commands.wait_angle(step.wait_value)
    if step.wait == "time":
        return drive + commands.wait_time(step.wait_value)
    return drive


def _with_wait(step: Step, value: int) -> Step:
    """The step with another wait argument (and its bytes rebuilt)."""
    changed = replace(step, wait_value=value)
    return replace(changed, raw=_step_bytes(changed))


def _segment_after(plan: PlanFile, s: float) -> LineSegment | ArcSegment | None:
    """The plan's driving segment that starts at or just after path position ``s`` (None past the end)."""
    acc = 0.0
    for g in plan.segments:
        if isinstance(g, TurnInPlace):
            continue
        if acc >= s - 1e-6:
            return g
        acc += g.length_m
    return None


def _exit_error(trial: _Engine, target: LineSegment | ArcSegment) -> float:
    """How far off the robot would end the segment after an arc: cross-track error at its end (m).

    For a line, the robot's offset from it plus the drift of going straight on to its end with the
    current heading error; for an arc (two arcs in a row), the heading error times its length.
    """
    heading = float(target.heading_at(0.0)[0])
    dth = math.remainder(trial.th - heading, 2.0 * math.pi)
    if isinstance(target, ArcSegment):
        return abs(dth) * target.length_m
    sx, sy = target.start
    ex, ey = target.end
    cross = -(trial.x - sx) * math.sin(heading) + (trial.y - sy) * math.cos(heading)
    along = (trial.x - sx) * math.cos(heading) + (trial.y - sy) * math.sin(heading)
    left = max(math.hypot(ex - sx, ey - sy) - along, 0.0)
    return abs(cross + left * math.sin(dth))


def _settled_after(trial: _Engine, later: Sequence[Step]) -> float:
    """Run the steps after a turning step until the wheels have settled; the distance moved meanwhile.

    Each later step's Drive is applied and its wait run, but the replay stops as soon as both wheels
    reach their targets (the heading then changes no more on a line), or at the next turning step.
    """
    moved = 0.0
    for step in later:
        raw = step.raw
        trial.run(raw[:5])  # its Drive
        if step.kind == "spin" or (step.kind == "drive" and step.radius_mm is not None):
            return moved + trial.settle()
        if step.wait != "distance":
            return moved + trial.settle()
        target = step.wait_value / 1000.0
        gone = 0.0
        while gone < target - 1e-12:
            if trial.left == trial.target_left and trial.right == trial.target_right:
                return moved + gone
            gone += trial.tick()[0]
        moved += gone
    return moved + trial.settle()


def _refine_turns(steps: list[Step], header: bytes, plan: PlanFile, fw: FirmwareModel) -> list[Step]:
    """Correct each turning step on the firmware model so the heading comes out right.

    The analytic leads assume symmetric wheel ramps; when a speed change coincides with a change of
    radius the ramps are not symmetric and an arc ends up to a degree or two off. For each arc (Wait
    Distance, integer mm within ``_REFINE_SPAN``) the wait is chosen that makes the heading right once
    the wheels have settled on what follows. For each spin, Wait Angle has 1° resolution, so the spin
    speed (30..70 mm/s) is chosen together with the angle: the stop overshoot grows with the speed,
    which lands the heading between whole degrees. Steps are fixed in order and the rest replayed
    from the corrected state. The last step of each leg gets the wait that brings the robot to rest
    closest to the leg's end point; other lines keep their analytic waits.
    """
    engine = _Engine(_start_pose(plan), fw, record=False)
    engine.run(header)
    out: list[Step] = []
    turns = [g for g in plan.segments if isinstance(g, TurnInPlace) and abs(math.degrees(g.sweep_rad)) >= 0.5]
    turn_index = 0
    for k, step in enumerate(steps):
        later = steps[k + 1 :]
        if step.kind == "spin" and later:
            turn = turns[turn_index]
            turn_index += 1
            goal = turn.start_heading_rad + turn.sweep_rad

            def spin_error(candidate: Step, later: Sequence[Step] = later, goal: float = goal) -> float:
                trial = engine.copy()
                trial.run(candidate.raw)
                trial.run(later[0].raw)  # the stop and its settle
                trial.settle()
                return abs(math.remainder(trial.th - goal, 2.0 * math.pi))

            sign = 1 if step.wait_value >= 0 else -1
            candidates = [step] + [
                _with_wait(replace(step, speed_mps=v_mm / 1000.0), sign * deg)
                for v_mm in range(30, 71, 2)
                for deg in range(max(0, abs(step.wait_value) - 3), abs(step.wait_value) + 4)
            ]
            step = min(candidates, key=spin_error)
        elif step.kind == "drive" and step.radius_mm is not None and later:
            target = _segment_after(plan, step.s_end_m)
            if target is not None:

                def arc_error(
                    value: int,
                    step: Step = step,
                    later: Sequence[Step] = later,
                    target: LineSegment | ArcSegment = target,
                ) -> float:
                    trial = engine.copy()
                    trial.run(_with_wait(step, value).raw)
                    _settled_after(trial, later)
                    return _exit_error(trial, target)

                lo, hi = max(0, step.wait_value - _REFINE_SPAN), step.wait_value + _REFINE_SPAN
                best = min(range(lo, hi + 1), key=arc_error)
                if arc_error(best) < arc_error(step.wait_value):
                    step = _with_wait(step, best)
        elif step.kind == "drive" and later and later[0].kind == "stop":
            end = _point_at_plan_s(plan, step.s_end_m)

            def rest_error(
                value: int, step: Step = step, stop: Step = later[0], end: FloatArray = end
            ) -> float:
                trial = engine.copy()
                trial.run(_with_wait(step, value).raw)
                trial.run(stop.raw)
                trial.settle()
                return math.hypot(trial.x - end[0], trial.y - end[1])

            lo, hi = max(0, step.wait_value - _REFINE_SPAN), step.wait_value + _REFINE_SPAN
            best = min(range(lo, hi + 1), key=rest_error)
            if rest_error(best) < rest_error(step.wait_value):
                step = _with_wait(step, best)
        engine.run(step.raw)
        out.append(step)
    return out


def _point_at_plan_s(plan: PlanFile, s: float) -> FloatArray:
    """The point of the plan's driving path at path position ``s`` (m)."""
    acc = 0.0
    drive = [g for g in plan.segments if not isinstance(g, TurnInPlace)]
    for g in drive:
        if s <= acc + g.length_m + 1e-9:
            return g.point_at(min(max(s - acc, 0.0), g.length_m))[0]
        acc += g.length_m
    return drive[-1].point_at(drive[-1].length_m)[0]
