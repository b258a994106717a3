"""Re-certify a loaded plan: the certificate in the file is never taken on trust (docs/design.md §5.2).

A plan is driven only if, under its embedded mission (or the mission given with ``--mission``):

1. its segments, profiled with the planner's own rules (``trajectory_from_segments``), pass the
   planner's certifier (``certify``): braking margin, accelerations, curvature, wheel speeds;
2. against the embedded mission, its samples are that profile (speed within 1 mm/s, position within
   5 mm): a hand edit, raised speeds or a changed robot (a decel raised from 0.1 to 1.0 makes the
   planner's profile faster than the samples) no longer matches. Against another mission the samples
   must stay at or below that mission's profile instead (a map with more room may allow more);
3. every sample keeps its braking distance: clearance(x, y) ≥ d(v), and the speed between samples
   changes no faster than accel / decel.

The first violation is an InputError (exit 2) naming the file and the sample or the certificate's
finding.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from create_vc.errors import InputError
from create_vc.mission import Mission
from create_vc.safety import SafetyModel, resolve_safety

#: Samples must match the re-profiled plan this closely (files round to 1e-6; re-profiling agrees to
#: ~1e-6 on every example mission).
SPEED_TOL_MPS = 1e-3
POSITION_TOL_M = 5e-3
TIME_TOL_S = 1e-3
#: Slack on the sampled braking margin (m) and on the sampled accelerations (m/s²), for the rounding.
MARGIN_TOL_M = 1e-5
ACCEL_TOL_MPS2 = 2e-3
#: The plan's start and goal must be the given mission's within this (m).
END_TOL_M = 0.01


def recertify(
    segments: Sequence[Any],
    samples: NDArray[np.float64],
    mission: Mission,
    source: str,
    *,
    embedded: bool = True,
    travel_time_s: float | None = None,
    safety: SafetyModel | None = None,
) -> None:
    """Refuse (InputError) a plan whose segments or samples fail certification under ``mission``.

    ``embedded``: ``mission`` is the plan's own (samples must equal the re-profiled plan); False for a
    mission given by the user (samples must stay under its profile; start and goal must match).
    """
    from create_vc.planner.trajectory import certify, trajectory_from_segments
    from create_vc.planner.workspace import Workspace

    robot = mission.robot
    model = resolve_safety(robot, safety)  # the model the plan was certified under (create_vc.safety)
    where = "its embedded mission" if embedded else f"the mission {mission.source or 'given'}"
    samples = np.asarray(samples, dtype=float)
    if not embedded:
        for name, pose, row in (("start", mission.start, samples[0]), ("goal", mission.goal, samples[-1])):
            gap = math.hypot(pose.x_m - row[1], pose.y_m - row[2])
            if gap > END_TOL_M:
                raise InputError(
                    f"{source}: the plan's {name} ({row[1]:.3f}, {row[2]:.3f}) is {gap:.3f} m from the "
                    f"{name} of {where}"
                )
    workspace = Workspace.from_mission(mission)
    try:
        trajectory = trajectory_from_segments(list(segments), workspace, robot, safety=model)
    except InputError as error:
        raise InputError(f"{source}: the plan's segments cannot be profiled under {where}: {error}") from None
    certificate = certify(trajectory, workspace, robot, safety=model)
    if not certificate.ok:
        raise InputError(f"{source}: fails re-certification under {where}: {certificate.violations[0]}")
    reference = trajectory.state_at_t(samples[:, 0])
    dv = samples[:, 4] - reference[:, 4]
    if embedded:
        off = np.hypot(samples[:, 1] - reference[:, 1], samples[:, 2] - reference[:, 2])
        bad = np.flatnonzero((np.abs(dv) > SPEED_TOL_MPS) | (off > POSITION_TOL_M))
        if bad.size:
            i = int(bad[0])
            raise InputError(
                f"{source}: samples[{i}]: speed {samples[i, 4]:.4f} m/s at ({samples[i, 1]:.3f}, "
                f"{samples[i, 2]:.3f}) where its segments under {where} give {reference[i, 4]:.4f} m/s at "
                f"({reference[i, 1]:.3f}, {reference[i, 2]:.3f}): the samples are not the certified "
                "profile (edited, or planned for another robot); plan again"
            )
        if travel_time_s is not None and abs(travel_time_s - trajectory.travel_time_s) > TIME_TOL_S:
            raise InputError(
                f"{source}: travel_time {travel_time_s:.3f} s, but its segments under {where} take "
                f"{trajectory.travel_time_s:.3f} s; plan again"
            )
    else:
        bad = np.flatnonzero(dv > SPEED_TOL_MPS)
        if bad.size:
            i = int(bad[0])
            raise InputError(
                f"{source}: samples[{i}]: speed {samples[i, 4]:.4f} m/s at ({samples[i, 1]:.3f}, "
                f"{samples[i, 2]:.3f}) is above the {reference[i, 4]:.4f} m/s safe under {where}"
            )
    clearance = np.asarray(workspace.clearance(samples[:, 1:3]), dtype=float)
    # Distance driven at each sample (for the localization margin m(s)), summed from the samples.
    driven = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(samples[:, 1:3], axis=0).T))))
    margin = model.braking_margin(clearance, driven, samples[:, 4])
    if np.any(margin < -MARGIN_TOL_M):
        i = int(np.argmax(margin < -MARGIN_TOL_M))
        raise InputError(
            f"{source}: samples[{i}]: braking margin {margin[i]:.4f} m at ({samples[i, 1]:.3f}, "
            f"{samples[i, 2]:.3f}) under {where}: clearance {clearance[i]:.4f} m < braking distance "
            f"from {samples[i, 4]:.3f} m/s"
        )
    dt = np.diff(samples[:, 0])
    accel = np.diff(samples[:, 4]) / np.where(dt > 0.0, dt, 1.0)
    over = (accel > robot.accel_mps2 + ACCEL_TOL_MPS2) | (-accel > robot.decel_mps2 + ACCEL_TOL_MPS2)
    if np.any(over):
        i = int(np.argmax(over))
        raise InputError(
            f"{source}: samples[{i + 1}]: speed changes at {accel[i]:+.3f} m/s² from the previous sample, "
            f"beyond accel {robot.accel_mps2} / decel {robot.decel_mps2} m/s² of {where}"
        )


def recertify_plan_file(plan_file: Any, mission: Mission | None = None) -> None:
    """``recertify`` for a loaded PlanFile (create_vc.plan_file), against ``mission`` when given."""
    recertify(
        plan_file.segments,
        plan_file.samples,
        mission if mission is not None else plan_file.mission,
        plan_file.source,
        embedded=mission is None,
        travel_time_s=plan_file.travel_time_s if mission is None else None,
        safety=getattr(plan_file, "safety", None),
    )
