"""The plan as the script compiler reads it: start pose, legs between rests, turns, path positions."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from create_vc.errors import PlanningError
from create_vc.plan_file import PlanFile
from create_vc.planner.trajectory import ArcSegment, LineSegment, Segment, TurnInPlace
from create_vc.script.firmware import CREATE1

FloatArray = NDArray[np.float64]

#: Longest travel one Wait Distance (156) can wait for: its argument is a signed 16-bit count of mm.
MAX_WAIT_DISTANCE_M = 32767 / 1000.0

# A plan piece as the compiler sees it: (index in plan.segments, segment). A turn with sweep 0 is a
# rest only (a turn too small for Wait Angle's 1°, or dropped to fit): the legs still stop there.
Piece = tuple[int, Segment]
#: A leg (maximal run of drive segments, with their plan indices) or a turn in place.
Item = list[tuple[int, LineSegment | ArcSegment]] | TurnInPlace


def start_pose(plan: PlanFile) -> tuple[float, float, float]:
    """The pose the script assumes the robot starts in (x m, y m, heading rad)."""
    first = plan.segments[0]
    if isinstance(first, TurnInPlace):
        heading = first.start_heading_rad
    elif plan.mission.start.heading_rad is not None:
        heading = plan.mission.start.heading_rad
    else:
        heading = float(first.heading_at(0.0)[0])
    return (plan.mission.start.x_m, plan.mission.start.y_m, heading)


def check_geometry(plan: PlanFile) -> None:
    """PlanningError for a segment no Drive/Wait Distance pair can drive (arc radius, length)."""
    max_radius_m = CREATE1.max_radius_m
    for i, seg in enumerate(plan.segments):
        if isinstance(seg, ArcSegment) and seg.radius_m > max_radius_m:
            raise PlanningError(
                f"{plan.source}: segments[{i}]: arc radius {seg.radius_m:.3f} m exceeds the Create's Drive "
                f"radius limit of {max_radius_m:g} m; a script cannot drive it (use create-vc run)"
            )
        if seg.length_m > MAX_WAIT_DISTANCE_M:
            raise PlanningError(
                f"{plan.source}: segments[{i}]: longer than Wait Distance's {MAX_WAIT_DISTANCE_M:g} m"
            )


def select_segments(plan: PlanFile) -> list[Piece]:
    """The plan's pieces; a turn too small for Wait Angle's 1° resolution becomes a rest only."""
    kept: list[Piece] = []
    for i, seg in enumerate(plan.segments):
        if isinstance(seg, TurnInPlace) and abs(math.degrees(seg.sweep_rad)) < 0.5:
            seg = TurnInPlace(seg.at, seg.start_heading_rad, 0.0)
        kept.append((i, seg))
    return kept


def items_of(pieces: Sequence[Piece]) -> list[Item]:
    """Legs (maximal runs of drive segments) and turns, in order."""
    items: list[Item] = []
    for i, seg in pieces:
        if isinstance(seg, TurnInPlace):
            items.append(seg)
        elif items and isinstance(items[-1], list):
            items[-1].append((i, seg))
        else:
            items.append([(i, seg)])
    return items


def segment_offsets(plan: PlanFile) -> dict[int, float]:
    """The plan's path position (m) at the start of each segment, by segment index."""
    out: dict[int, float] = {}
    acc = 0.0
    for i, seg in enumerate(plan.segments):
        out[i] = acc
        acc += seg.length_m
    return out


def segment_after(plan: PlanFile, s: float) -> LineSegment | ArcSegment | None:
    """The plan's driving segment that starts at or just after path position ``s`` (None past the end)."""
    acc = 0.0
    for g in plan.segments:
        if isinstance(g, TurnInPlace):
            continue
        if acc >= s - 1e-6:
            return g
        acc += g.length_m
    return None


def point_at_plan_s(plan: PlanFile, s: float) -> FloatArray:
    """The point of the plan's driving path at path position ``s`` (m)."""
    acc = 0.0
    drive = [g for g in plan.segments if not isinstance(g, TurnInPlace)]
    for g in drive:
        if s <= acc + g.length_m + 1e-9:
            return g.point_at(min(max(s - acc, 0.0), g.length_m))[0]
        acc += g.length_m
    return drive[-1].point_at(drive[-1].length_m)[0]
