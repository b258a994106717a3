"""An independent check of a planned trajectory, for tests: nothing here calls the planner's ``certify``.

The planner certifies its own plans, so a test that re-runs ``certify`` cannot fail. This module checks
the same promises from first principles instead, on the timed states the planner hands over:

- clearance: exact, from shapely on the mission's own polygons (distance to the nearest obstacle or
  boundary edge minus radius and safety margin; points outside the free space fail), at every dense
  state (≤ 2.5 mm apart at 0.5 m/s), less the localization margin m0 + k·s (s: the ground covered so
  far, summed from the states' own positions), against the braking distance v'²/(2·decel) +
  (reaction_time + latency)·v' with v' = v + speed reserve (v > 0), the parameters read from the plan's
  SafetyModel (its fields only; none of its methods) or, without one, reaction time only (the paper's);
- accelerations: finite differences Δv/Δt of consecutive states, within accel and decel;
- distance: the robot cannot cover more ground between two states than its speeds allow;
- wheels: |v| + |Δheading/Δt|·b/2 within the firmware's 0.5 m/s per wheel (outer wheel on arcs, spins);
- the plan file's samples: at most 0.05 s apart, starting at the mission's start and ending at its goal
  (and headings, when given), at rest at both ends, no speed above max_speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray

from create_vc.mission import Mission
from create_vc.safety import SafetyModel
from firmware_protocol.robot_spec import robot_spec

FloatArray = NDArray[np.float64]

#: Time between the dense states the clearance and the accelerations are checked at (s).
DENSE_DT_S = 0.005
#: The plan file's promised sample spacing (s).
SAMPLE_DT_S = 0.05
#: Slack for float rounding: clearance (m), relative acceleration and speed.
CLEARANCE_TOL_M = 1e-6
REL_TOL = 1e-6


@dataclass(frozen=True)
class PlanCheck:
    """What the independent check measured, and every promise the plan broke (empty: none)."""

    min_braking_margin_m: float
    max_accel_mps2: float
    max_decel_mps2: float
    max_wheel_speed_mps: float
    max_sample_gap_s: float
    states_checked: int
    violations: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.violations


def exact_clearance(mission: Mission, points: FloatArray) -> FloatArray:
    """Clearance of the robot centred at each point (m): distance to the nearest wall or obstacle edge
    minus radius and safety margin; −inf where the point is outside the boundary or inside an obstacle."""
    boundary = shapely.Polygon(mission.world.boundary)
    obstacles = [shapely.Polygon(o) for o in mission.world.obstacles]
    pts = shapely.points(points[:, 0], points[:, 1])
    dist = shapely.distance(boundary.exterior, pts)
    inside = shapely.contains(boundary, pts) | shapely.touches(boundary, pts)
    if obstacles:
        blocked = shapely.union_all(obstacles)
        dist = np.minimum(dist, shapely.distance(blocked.boundary, pts))
        inside &= ~shapely.contains(blocked, pts)
    clearance = dist - mission.robot.radius_m - mission.robot.safety_margin_m
    return np.where(inside, clearance, -math.inf)


def braking_and_margin(
    mission: Mission, states: FloatArray, safety: SafetyModel | None
) -> tuple[FloatArray, FloatArray, float]:
    """(braking distance, localization margin, d(braking)/dv bound) at each state, worked out here."""
    robot = mission.robot
    v = states[:, 4]
    if safety is None:
        delay, reserve, m0, k = robot.reaction_time_s, 0.0, 0.0, 0.0
    else:
        delay = safety.reaction_time_s + safety.latency_s
        reserve, m0, k = safety.speed_reserve_mps, safety.margin_base_m, safety.margin_per_m
    moving = v + reserve
    braking = np.where(v > 0.0, moving * moving / (2.0 * robot.decel_mps2) + delay * moving, 0.0)
    driven = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(states[:, 1:3], axis=0).T))))
    d_brake_dv = (float(np.max(v)) + reserve) / robot.decel_mps2 + delay
    return braking, m0 + k * driven, d_brake_dv


def check_states(
    mission: Mission, states: FloatArray, rounding: float = 0.0, safety: SafetyModel | None = None
) -> tuple[float, float, float, float, list[str]]:
    """Braking margin, accelerations, distance and wheel speeds on timed states [t, x, y, heading, v].

    ``rounding`` is how far each number may be off (a plan file rounds to 1e-6); the tolerances grow
    by what that can change: a position or speed error in the margin, a speed or time error in Δv/Δt.
    The braking margin is c − m(s) − d(v) under ``safety`` (None: c − v²/(2·decel) − reaction·v).
    """
    robot = mission.robot
    found: list[str] = []
    t, xy, heading, v = states[:, 0], states[:, 1:3], states[:, 3], states[:, 4]
    braking, loc_margin, d_brake_dv = braking_and_margin(mission, states, safety)
    margin = exact_clearance(mission, xy) - loc_margin - braking
    k = int(np.argmin(margin))
    if margin[k] < -CLEARANCE_TOL_M - rounding * (2.0 + d_brake_dv):
        found.append(f"braking margin {margin[k]:.6f} m at t = {t[k]:.3f} s ({xy[k, 0]:.3f}, {xy[k, 1]:.3f})")
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        found.append("time does not increase")
        return float(margin[k]), math.nan, math.nan, math.nan, found
    acc = np.diff(v) / dt
    acc_tol = 1e-9 + float(np.max(2.0 * rounding * (1.0 + np.abs(acc)) / dt))
    max_acc, max_dec = float(max(0.0, acc.max())), float(max(0.0, -acc.min()))
    if max_acc > robot.accel_mps2 * (1.0 + REL_TOL) + acc_tol:
        found.append(f"acceleration {max_acc:.6f} m/s² above {robot.accel_mps2}")
    if max_dec > robot.decel_mps2 * (1.0 + REL_TOL) + acc_tol:
        found.append(f"deceleration {max_dec:.6f} m/s² above {robot.decel_mps2}")
    # Within Δt the speed can rise above both ends by at most a·Δt/2, so the ground covered is bounded.
    a_max = max(robot.accel_mps2, robot.decel_mps2)
    chord = np.hypot(*np.diff(xy, axis=0).T)
    reach = dt * np.maximum(v[:-1], v[1:]) + 0.25 * a_max * dt * dt + 1e-9 + 4.0 * rounding
    j = int(np.argmax(chord - reach))
    if chord[j] > reach[j]:
        found.append(f"moves {chord[j]:.6f} m in {dt[j]:.4f} s at t = {t[j]:.3f} s, faster than its speeds")
    spec = robot_spec(robot.model)
    turn_rate = np.abs(np.angle(np.exp(1j * np.diff(heading)))) / dt
    wheel = 0.5 * (v[:-1] + v[1:]) + turn_rate * spec.half_track_m
    w = int(np.argmax(wheel))
    # the mean over Δt of a speed that may change by a·Δt within it
    if wheel[w] > spec.max_wheel_speed_mps * (1.0 + REL_TOL) + a_max * dt[w] + 4.0 * rounding / dt[w]:
        found.append(f"wheel speed {wheel[w]:.6f} m/s at t = {t[w]:.3f} s above {spec.max_wheel_speed_mps}")
    return float(margin[k]), max_acc, max_dec, float(wheel.max()), found


def check_samples(mission: Mission, samples: FloatArray) -> tuple[float, list[str]]:
    """The plan file's samples: spacing, rest and poses at both ends, the speed cap."""
    found: list[str] = []
    gap = float(np.max(np.diff(samples[:, 0])))
    if gap > SAMPLE_DT_S + 1e-9:
        found.append(f"samples {gap:.4f} s apart (more than {SAMPLE_DT_S} s)")
    if samples[0, 0] != 0.0 or samples[0, 4] != 0.0 or samples[-1, 4] != 0.0:
        found.append("the samples do not start at t = 0 at rest and end at rest")
    for name, pose, row in (("start", mission.start, samples[0]), ("goal", mission.goal, samples[-1])):
        if math.hypot(row[1] - pose.x_m, row[2] - pose.y_m) > 1e-6:
            found.append(f"the samples {name} at ({row[1]:.4f}, {row[2]:.4f}), not at the mission's {name}")
        if pose.heading_rad is not None and abs(math.remainder(row[3] - pose.heading_rad, math.tau)) > 1e-6:
            found.append(f"the {name} heading is {row[3]:.4f} rad, not the mission's {pose.heading_rad:.4f}")
    if np.any(samples[:, 4] < 0.0) or np.max(samples[:, 4]) > mission.robot.max_speed_mps * (1.0 + REL_TOL):
        found.append("a speed is negative or above max_speed")
    return gap, found


def check_trajectory(mission: Mission, trajectory: object, safety: SafetyModel | None = None) -> PlanCheck:
    """Check a planned trajectory (anything with ``sample(dt)`` giving [t, x, y, heading, v] rows) under
    the safety model it was planned with (None: the paper's, reaction time only)."""
    dense = np.asarray(trajectory.sample(DENSE_DT_S), dtype=float)  # type: ignore[attr-defined]
    samples = np.asarray(trajectory.sample(SAMPLE_DT_S), dtype=float)  # type: ignore[attr-defined]
    margin, acc, dec, wheel, found = check_states(mission, dense, safety=safety)
    gap, more = check_samples(mission, samples)
    more_states = check_states(mission, samples, safety=safety)[4]  # the hand-off itself, at its own spacing
    return PlanCheck(
        min_braking_margin_m=margin,
        max_accel_mps2=acc,
        max_decel_mps2=dec,
        max_wheel_speed_mps=wheel,
        max_sample_gap_s=gap,
        states_checked=len(dense) + len(samples),
        violations=tuple(found + more + [f"plan samples: {m}" for m in more_states]),
    )
