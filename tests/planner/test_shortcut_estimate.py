"""The shortcut estimate's fast paths (planner.shortcut, issue 17) give the plain computation's floats.

``quick_time`` works on Python floats and raw ufunc calls, and ``_SampledField`` measures pieces in
batches; both promise the very floats of the straightforward computation. The reference here builds
the estimate from the public pieces it stands for: one piece measured at a time on a fresh field, the
braking limit from ``braking.stoppable_speed``, and the profile from ``max_velocity_profile`` and
``profile_times``. Equality is exact (``==``), not approximate: a shortcut decision compares estimates.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from create_vc.braking import stoppable_speed
from create_vc.errors import PlanningError
from create_vc.geometry import wrap_angle
from create_vc.mission import Mission, Pose, Robot, World
from create_vc.planner.limits import turn_duration_s
from create_vc.planner.profile import max_velocity_profile, profile_times
from create_vc.planner.shortcut import ESTIMATE_STEP_M, _SampledField, quick_time
from create_vc.planner.workspace import Workspace

ROBOT = Robot(
    model="create1", radius_m=0.17, max_speed_mps=0.5, accel_mps2=0.1, decel_mps2=0.1, min_turn_radius_m=0.3
)
LAGGY = Robot(
    model="create2",
    radius_m=0.17,
    max_speed_mps=0.4,
    accel_mps2=0.3,
    decel_mps2=0.2,
    min_turn_radius_m=0.0,
    reaction_time_s=0.1,
)
# A 5 m × 4.6 m room with three blocks (the layout of missions/paper_experiment.yaml).
BLOCKS = (
    ((1.2, 2.205), (3.8, 2.205), (3.8, 2.8), (1.2, 2.8)),
    ((1.2, 1.3), (3.8, 1.3), (3.8, 1.795), (1.2, 1.795)),
    ((1.2, 0.0), (3.8, 0.0), (3.8, 0.6), (1.2, 0.6)),
)
ROOM = Mission(
    ROBOT, World(((0, 0), (5.0, 0), (5.0, 4.6), (0, 4.6)), BLOCKS), Pose(0.6, 2.0, 0.0), Pose(4.4, 2.0)
)


def _field(robot: Robot) -> _SampledField:
    ws = Workspace.from_mission(ROOM)
    return _SampledField(robot, ws.inflation_m, np.asarray(ws.wall_segments, dtype=float))


def _piece_alone(robot: Robot, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The piece's clearance samples, measured on a fresh field with nothing else in the batch."""
    return _field(robot).piece(a, b)


def _reference_time(pts: np.ndarray, robot: Robot, heading: float | None) -> float:
    """The estimate, written out plainly from its definition (shortcut.quick_time's docstring)."""
    fresh = _field(robot)
    d = np.diff(pts, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    if seg.min() < 1e-9:
        return math.inf
    s_v = np.concatenate(([0.0], np.cumsum(seg)))
    s_parts, c_parts = [np.zeros(1)], []
    for k in range(len(pts) - 1):
        ck = _piece_alone(robot, pts[k], pts[k + 1])
        c_parts.append(ck if k == 0 else ck[1:])
        s_parts.append(s_v[k] + seg[k] * np.linspace(0.0, 1.0, ck.size)[1:])
    s, c = np.concatenate(s_parts), np.concatenate(c_parts)
    c_int = 0.5 * (c[:-1] + c[1:] - np.diff(s))
    if c_int.min() <= 0.0:
        return math.inf
    c_node = np.minimum(np.concatenate((c_int[:1], c_int)), np.concatenate((c_int, c_int[-1:])))
    lim = np.minimum(stoppable_speed(c_node, robot.decel_mps2, robot.reaction_time_s), robot.max_speed_mps)
    stops = 0.0
    if len(pts) > 2:
        u = d / seg[:, None]
        bend = np.arctan2(
            np.abs(u[:-1, 0] * u[1:, 1] - u[:-1, 1] * u[1:, 0]), np.einsum("ij,ij->i", u[:-1], u[1:])
        )
        tan = np.concatenate(([0.0], fresh.corner_radius_m * np.tan(np.minimum(bend, 3.0) / 2.0), [0.0]))
        tan[1:-1][bend <= 1e-3] = 0.0
        corners = [k for k in range(1, tan.size - 1) if tan[k] > 0.0]
        ends = [0, *corners, tan.size - 1]
        stop = set()
        for a, b in zip(ends[:-1], ends[1:], strict=True):
            if tan[a] + tan[b] > s_v[b] - s_v[a] + 1e-12:
                j = a if tan[a] >= tan[b] else b
                if 0 < j < tan.size - 1:
                    stop.add(j)
        for k in corners:
            if k not in stop:
                near = (s >= s_v[k] - tan[k]) & (s < s_v[k] + tan[k])
                lim[near] = np.minimum(lim[near], fresh.corner_speed_mps)
        for k in corners:
            if k in stop:
                lim[int(np.searchsorted(s, s_v[k] - 1e-9))] = 1e-6
                stops += turn_duration_s(float(bend[k - 1]), robot)
    try:
        v = max_velocity_profile(s, lim, robot.accel_mps2, robot.decel_mps2)
    except PlanningError:
        return math.inf
    total = float(profile_times(s, v)[-1]) + stops
    if heading is not None:
        sweep = wrap_angle(math.atan2(d[0, 1], d[0, 0]) - heading)
        if abs(sweep) > 1e-6:
            total += turn_duration_s(sweep, robot)
    return total


def _polylines(rng: np.random.Generator, count: int) -> list[np.ndarray]:
    """Walks where clearance sets the speed: east along the top block (smooth, or zigzags whose corners
    are too tight for their tangents) and through the corridor between the blocks."""
    out = []
    for i in range(count):
        n = int(rng.integers(2, 12))
        if i % 3 == 2:  # the 0.41 m corridor at y = 2
            start, lateral = np.array([0.6, 2.0]), 0.01
        else:  # over the top block (y ≤ 2.8), where the robot (0.17 m) keeps under a metre of clearance
            start, lateral = np.array([rng.uniform(0.5, 2.0), rng.uniform(3.0, 3.6)]), (0.1, 0.3)[i % 3]
        steps = np.column_stack((rng.uniform(0.05, 0.6, n - 1), rng.normal(scale=lateral, size=n - 1)))
        if i % 3 == 1:
            steps[1::2, 0] *= -0.5
        out.append(np.vstack((start, start + np.cumsum(steps, axis=0))))
    return out


@pytest.mark.parametrize("robot", [ROBOT, LAGGY], ids=["create1", "reaction-time"])
def test_quick_time_is_the_plain_estimate_to_the_last_bit(robot: Robot) -> None:
    rng = np.random.default_rng(17)
    field_ = _field(robot)  # one field for all: its cache and batches must not change a value
    finite = 0
    for pts in _polylines(rng, 60):
        heading = float(rng.uniform(-math.pi, math.pi)) if rng.random() < 0.5 else None
        try:
            want: float | str = _reference_time(pts, robot, heading)
        except PlanningError as error:  # the profile's "at rest" error is the estimate's too
            want = str(error)
        try:
            got: float | str = quick_time(pts, field_, robot, heading)
        except PlanningError as error:
            got = str(error)
        assert got == want
        finite += isinstance(want, float) and math.isfinite(want)
    assert 20 <= finite < 60  # both kinds of outcome were exercised


def test_pieces_measured_in_one_batch_equal_pieces_measured_alone() -> None:
    rng = np.random.default_rng(3)
    ends = rng.uniform((0.2, 0.2), (4.8, 4.4), size=(40, 2))
    rows = ends.tolist()
    field_ = _field(ROBOT)
    field_.prefetch(rows, [(i, j) for i in range(0, 40, 4) for j in range(i + 1, min(40, i + 6))])
    for i in range(0, 40, 4):
        for j in range(i + 1, min(40, i + 6)):
            alone = _piece_alone(ROBOT, ends[i], ends[j])
            np.testing.assert_array_equal(field_.piece(ends[i], ends[j]), alone)
            step = float(np.hypot(*(ends[j] - ends[i]))) / (alone.size - 1)
            assert field_.chord_floor(ends[i], ends[j]) == float(
                np.min(0.5 * (alone[:-1] + alone[1:] - step))
            )
            assert (
                alone.size == max(1, math.ceil(float(np.hypot(*(ends[j] - ends[i]))) / ESTIMATE_STEP_M)) + 1
            )


def test_batches_with_a_wall_tree_equal_pieces_measured_alone() -> None:
    # Over 150 walls the field queries a tree per piece; the batch must still give each piece's floats.
    rng = np.random.default_rng(5)
    centres = rng.uniform(0.0, 20.0, size=(200, 2))
    angles = rng.uniform(0.0, math.pi, size=200)
    half = 0.3 * np.column_stack((np.cos(angles), np.sin(angles)))
    walls = np.stack((centres - half, centres + half), axis=1)
    batch, single = _SampledField(ROBOT, 0.17, walls), _SampledField(ROBOT, 0.17, walls)
    pts = rng.uniform(0.0, 20.0, size=(30, 2))
    rows = pts.tolist()
    batch.prefetch(rows, [(i, i + 1) for i in range(29)])
    for i in range(29):
        np.testing.assert_array_equal(batch.piece(pts[i], pts[i + 1]), single.piece(pts[i], pts[i + 1]))
        single_alone = _SampledField(ROBOT, 0.17, walls)
        assert batch.chord_floor(pts[i], pts[i + 1]) == single_alone.chord_floor(pts[i], pts[i + 1])
