"""The roadmap's input segments: the rounding fast path gives what set_precision + noding give."""

from __future__ import annotations

import numpy as np
import pytest

from create_vc.mission import Mission, World
from create_vc.planner import roadmap
from create_vc.planner.workspace import Workspace
from tests.support.worlds import ROBOT, box
from tools.bench_plan import hall_mission, random_mission


def _inputs(ws: Workspace) -> tuple[np.ndarray, int]:
    minx, miny, maxx, maxy = ws.bounds
    origin = np.array([round((minx + maxx) / 2.0), round((miny + maxy) / 2.0)], dtype=float)
    half = float(np.max(np.abs(np.array([minx, maxx, miny, maxy]) - np.repeat(origin, 2))))
    return origin, roadmap.choose_scaling_factor(half + 1.0)


def _slow(ws: Workspace, monkeypatch: pytest.MonkeyPatch) -> np.ndarray:
    origin, factor = _inputs(ws)
    with monkeypatch.context() as m:
        m.setattr(roadmap, "_snapped_if_clear", lambda *args: None)
        return roadmap._input_segments(ws, origin, factor)


@pytest.mark.parametrize("mission", [hall_mission(400, 2), random_mission(400, 2)], ids=["hall", "room"])
def test_fast_path_equals_snapping_and_noding(mission: Mission, monkeypatch: pytest.MonkeyPatch) -> None:
    ws = Workspace.from_mission(mission)
    origin, factor = _inputs(ws)
    fast = roadmap._snapped_if_clear(ws, origin, factor)
    assert fast is not None  # well separated obstacles: the fast path applies
    assert np.array_equal(fast, _slow(ws, monkeypatch))


def test_fast_path_declines_when_walls_touch(monkeypatch: pytest.MonkeyPatch) -> None:
    # An obstacle touching the wall, and two obstacles 10 µm apart (one grid step at this size).
    world = World(box(0, 0, 6, 4), (box(0, 1, 1, 2), box(2, 2, 3, 3), box(3.00001, 2, 4, 3)))
    ws = Workspace(world, ROBOT)
    origin, factor = _inputs(ws)
    assert roadmap._snapped_if_clear(ws, origin, factor) is None
    assert np.array_equal(roadmap._input_segments(ws, origin, factor), _slow(ws, monkeypatch))
