"""Turn refinement: correct each arc's wait and each spin's speed and angle on the firmware model.

The analytic waits of ``layout`` assume symmetric wheel ramps; replaying the script on the firmware
model (``Engine``) shows where a heading comes out off, and each turning step is re-chosen, in order,
so that the heading is right once the wheels have settled on what follows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from create_vc.geometry import wrap_angle
from create_vc.plan_file import PlanFile
from create_vc.planner.trajectory import ArcSegment, LineSegment, TurnInPlace
from create_vc.script.firmware import Engine, FirmwareModel
from create_vc.script.layout import Step, with_wait
from create_vc.script.pieces import point_at_plan_s, segment_after, start_pose

FloatArray = NDArray[np.float64]

#: How far (mm or degrees) the refinement may move a turning step's wait from its analytic value.
REFINE_SPAN = 60


def _exit_error(trial: Engine, target: LineSegment | ArcSegment) -> float:
    """How far off the robot would end the segment after an arc: cross-track error at its end (m).

    For a line, the robot's offset from it plus the drift of going straight on to its end with the
    current heading error; for an arc (two arcs in a row), the heading error times its length.
    """
    heading = float(target.heading_at(0.0)[0])
    dth = wrap_angle(trial.th - heading)
    if isinstance(target, ArcSegment):
        return abs(dth) * target.length_m
    sx, sy = target.start
    ex, ey = target.end
    cross = -(trial.x - sx) * math.sin(heading) + (trial.y - sy) * math.cos(heading)
    along = (trial.x - sx) * math.cos(heading) + (trial.y - sy) * math.sin(heading)
    left = max(math.hypot(ex - sx, ey - sy) - along, 0.0)
    return abs(cross + left * math.sin(dth))


def _settled_after(trial: Engine, later: Sequence[Step]) -> float:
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


def refine_turns(steps: list[Step], header: bytes, plan: PlanFile, fw: FirmwareModel) -> list[Step]:
    """Correct each turning step on the firmware model so the heading comes out right.

    The analytic leads assume symmetric wheel ramps; when a speed change coincides with a change of
    radius the ramps are not symmetric and an arc ends up to a degree or two off. For each arc (Wait
    Distance, integer mm within ``REFINE_SPAN``) the wait is chosen that makes the heading right once
    the wheels have settled on what follows. For each spin, Wait Angle has 1° resolution, so the spin
    speed (30..70 mm/s) is chosen together with the angle: the stop overshoot grows with the speed,
    which lands the heading between whole degrees. Steps are fixed in order and the rest replayed
    from the corrected state. The last step of each leg gets the wait that brings the robot to rest
    closest to the leg's end point; other lines keep their analytic waits.
    """
    engine = Engine(start_pose(plan), fw, record=False)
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
                return abs(wrap_angle(trial.th - goal))

            sign = 1 if step.wait_value >= 0 else -1
            candidates = [step] + [
                with_wait(replace(step, speed_mps=v_mm / 1000.0), sign * deg, fw)
                for v_mm in range(30, 71, 2)
                for deg in range(max(0, abs(step.wait_value) - 3), abs(step.wait_value) + 4)
            ]
            step = min(candidates, key=spin_error)
        elif step.kind == "drive" and step.radius_mm is not None and later:
            target = segment_after(plan, step.s_end_m)
            if target is not None:

                def arc_error(
                    value: int,
                    step: Step = step,
                    later: Sequence[Step] = later,
                    target: LineSegment | ArcSegment = target,
                ) -> float:
                    trial = engine.copy()
                    trial.run(with_wait(step, value, fw).raw)
                    _settled_after(trial, later)
                    return _exit_error(trial, target)

                lo, hi = max(0, step.wait_value - REFINE_SPAN), step.wait_value + REFINE_SPAN
                best = min(range(lo, hi + 1), key=arc_error)
                if arc_error(best) < arc_error(step.wait_value):
                    step = with_wait(step, best, fw)
        elif step.kind == "drive" and later and later[0].kind == "stop":
            end = point_at_plan_s(plan, step.s_end_m)

            def rest_error(
                value: int, step: Step = step, stop: Step = later[0], end: FloatArray = end
            ) -> float:
                trial = engine.copy()
                trial.run(with_wait(step, value, fw).raw)
                trial.run(stop.raw)
                trial.settle()
                return math.hypot(trial.x - end[0], trial.y - end[1])

            lo, hi = max(0, step.wait_value - REFINE_SPAN), step.wait_value + REFINE_SPAN
            best = min(range(lo, hi + 1), key=rest_error)
            if rest_error(best) < rest_error(step.wait_value):
                step = with_wait(step, best, fw)
        engine.run(step.raw)
        out.append(step)
    return out
