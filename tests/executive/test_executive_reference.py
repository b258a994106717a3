"""ReferencePath: arc-length geometry, windowed projection, plan speed by progress."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_executive_plans import l_path_point, l_plan

from create_vc.errors import InputError
from create_vc.executive.reference import ReferencePath, wrap_angle
from create_vc.geometry import ArcSegment, LineSegment, TurnInPlace

LENGTH = 2.0 + math.pi / 4


@pytest.fixture(scope="module")
def ref() -> ReferencePath:
    return ReferencePath.from_plan_dict(l_plan())


def test_length_and_points_match_the_exact_geometry(ref: ReferencePath) -> None:
    assert ref.length_m == pytest.approx(LENGTH)
    for s in np.linspace(0, LENGTH, 37):
        x, y, h, _ = ref.at(float(s))
        ex, ey, eh = l_path_point(float(s))
        assert (x, y) == pytest.approx((ex, ey), abs=1e-9)
        assert wrap_angle(h - eh) == pytest.approx(0.0, abs=1e-9)


def test_curvature_is_piecewise(ref: ReferencePath) -> None:
    assert ref.at(0.5)[3] == 0.0
    assert ref.at(1.3)[3] == pytest.approx(2.0)
    assert ref.at(2.5)[3] == 0.0


@settings(max_examples=200, deadline=None)
@given(s=st.floats(0.05, LENGTH - 0.05), offset=st.floats(-0.1, 0.1), dh=st.floats(-1.0, 1.0))
def test_projection_recovers_progress_and_signed_errors(
    ref: ReferencePath, s: float, offset: float, dh: float
) -> None:
    x, y, h = l_path_point(s)
    # move `offset` along the left normal
    px, py = x - math.sin(h) * offset, y + math.cos(h) * offset
    p = ref.project(px, py, h + dh, s_prev_m=s - 0.02, back_m=0.05, ahead_m=0.25)
    assert p.s_m == pytest.approx(s, abs=2e-3 + abs(offset) * 1e-2)
    assert p.lateral_error_m == pytest.approx(offset, abs=1e-4)
    assert p.heading_error_rad == pytest.approx(dh, abs=5e-3)


def test_projection_window_never_jumps_across_the_path() -> None:
    # A hairpin: east 1 m, U-turn (r = 0.2), west 1 m. A point between the legs, near the outbound leg,
    # must stay on the outbound leg while the previous s is there, even though the return leg is as close.
    segs = [
        LineSegment((0.0, 0.0), (1.0, 0.0)),
        ArcSegment((1.0, 0.2), 0.2, -math.pi / 2, math.pi),
        LineSegment((1.0, 0.4), (0.0, 0.4)),
    ]
    samples = [[0, 0, 0, 0, 0], [10, 0, 0.4, math.pi, 0]]
    ref = ReferencePath(segs, samples)
    p = ref.project(0.3, 0.21, 0.0, s_prev_m=0.3)
    assert p.s_m == pytest.approx(0.3, abs=1e-6)
    assert p.lateral_error_m == pytest.approx(0.21, abs=1e-6)


def test_speed_follows_the_plan_by_progress(ref: ReferencePath) -> None:
    assert ref.speed_at(0.0) == pytest.approx(0.0, abs=1e-6)
    assert ref.speed_at(LENGTH) == pytest.approx(0.0, abs=1e-6)
    assert ref.speed_at(1.4) == pytest.approx(0.3, abs=1e-3)
    # accelerating part: v = √(2 a s), linear interpolation between samples stays just below it
    assert ref.speed_at(0.2) == pytest.approx(math.sqrt(2 * 0.1 * 0.2), abs=5e-3)
    assert ref.speed_at(0.2) <= math.sqrt(2 * 0.1 * 0.2) + 1e-9


def test_turn_segments_make_stops_and_start_heading() -> None:
    plan = l_plan(turn_at_start=math.pi / 2)
    ref = ReferencePath.from_plan_dict(plan)
    assert ref.start_heading() == pytest.approx(0.0)
    assert ref.turns[0].s_m == 0.0
    assert ref.stops() == [pytest.approx(LENGTH)]
    mid = ReferencePath(
        [
            LineSegment((0.0, 0.0), (1.0, 0.0)),
            TurnInPlace((1.0, 0.0), 0.0, math.pi / 2),
            LineSegment((1.0, 0.0), (1.0, 1.0)),
        ],
        [[0, 0, 0, 0, 0], [20, 1, 1, math.pi / 2, 0]],
    )
    assert mid.stops() == [pytest.approx(1.0), pytest.approx(2.0)]
    assert mid.heading_after(1.0) == pytest.approx(math.pi / 2)


@pytest.mark.parametrize(
    "segments, samples",
    [
        ([{"kind": "spiral"}], [[0, 0, 0, 0, 0], [1, 0, 0, 0, 0]]),
        ([{"kind": "line", "start": [0, 0]}], [[0, 0, 0, 0, 0], [1, 0, 0, 0, 0]]),
        (
            [{"kind": "arc", "center": [0, 0], "radius": -1, "start_angle": 0, "sweep": 1}],
            [[0, 0, 0, 0, 0]] * 2,
        ),
        ([{"kind": "line", "start": [0, 0], "end": [1, 0]}], [[0, 0, 0, 0]]),
    ],
)
def test_malformed_plans_are_input_errors(segments: list, samples: list) -> None:
    with pytest.raises(InputError):
        ReferencePath(segments, samples)
    with pytest.raises(InputError):
        ReferencePath.from_plan_dict({"segments": segments, "samples": samples})


def test_non_segments_are_input_errors_not_guesses() -> None:
    # A class whose name contains "line" used to pass as a line; only the geometry types do now.
    class Outline:
        start, end = (0.0, 0.0), (1.0, 0.0)

    with pytest.raises(InputError, match="expected a line, arc or turn"):
        ReferencePath([Outline()], [[0, 0, 0, 0, 0], [1, 1, 0, 0, 0]])


def test_a_plan_file_and_its_json_give_the_same_reference(tmp_path: Path) -> None:
    from create_vc.mission import load_mission
    from create_vc.plan_file import load_plan, plan_to_dict, write_plan
    from create_vc.planner import plan_mission

    root = Path(__file__).resolve().parents[2]
    plan = plan_mission(load_mission(root / "missions" / "paper_experiment.yaml"))
    write_plan(plan, tmp_path / "plan.json")
    typed = ReferencePath.from_plan(load_plan(tmp_path / "plan.json"))
    raw = ReferencePath.from_plan_dict(plan_to_dict(plan))
    assert typed.length_m == pytest.approx(plan.trajectory.length_m, abs=1e-5)
    assert typed.length_m == raw.length_m and len(typed.pieces) == len(raw.pieces)
    assert [p.segment for p in typed.pieces] == [p.segment for p in raw.pieces]
    for s in np.linspace(0.0, typed.length_m, 53):
        assert typed.at(float(s)) == raw.at(float(s))
        # the path agrees with the planner's own geometry to the plan file's µm rounding
        x, y, h = plan.trajectory.pose_at_s([float(s)])[0]
        px, py, ph, _ = typed.at(float(s))
        assert (px, py) == pytest.approx((x, y), abs=1e-5)
        assert wrap_angle(ph - h) == pytest.approx(0.0, abs=1e-4)
    assert typed.speed_at(typed.length_m / 2) == raw.speed_at(raw.length_m / 2)
