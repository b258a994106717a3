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


def _edges(rows):
    """Stand-ins for pyvoronoi's Edge objects: (start, end, twin, cell, is_primary, is_linear) per edge."""
    from types import SimpleNamespace

    return [SimpleNamespace(start=s, end=e, twin=t, cell=c, is_primary=p, is_linear=lin)
            for s, e, t, c, p, lin in rows]


def _expected(rows):
    """What _candidate_edges must give, edge by edge: finite primary edges with index < twin."""
    keep = [i for i, (s, e, t, _, p, _) in enumerate(rows) if i < t and p and s >= 0 and e >= 0]
    return ([rows[i][0] for i in keep], [rows[i][1] for i in keep], [rows[i][3] for i in keep],
            [rows[rows[i][2]][3] for i in keep], [rows[i][5] for i in keep])


@pytest.mark.parametrize("paired", [True, False])
def test_candidate_edges_reads_pairs_or_any_twin_layout(paired: bool) -> None:
    from create_vc.planner.roadmap import _candidate_edges

    rng = np.random.default_rng(3)
    n = 40
    order = np.arange(n) if paired else rng.permutation(n)  # twin pairs (order[2k], order[2k + 1])
    twin = np.empty(n, dtype=int)
    twin[order[0::2]], twin[order[1::2]] = order[1::2], order[0::2]
    rows = [(int(rng.integers(-1, 9)), int(rng.integers(-1, 9)), int(twin[i]), int(rng.integers(0, 20)),
             bool(rng.integers(0, 2)), bool(rng.integers(0, 2))) for i in range(n)]
    got = _candidate_edges(_edges(rows))
    want = _expected(rows)
    assert len(want[0]) > 3
    for g, w in zip(got, want, strict=True):
        assert g.tolist() == w


def test_sorted_unique_segments_is_np_unique_of_the_oriented_rows() -> None:
    rng = np.random.default_rng(5)
    for n in (0, 1, 2, 7, 60):
        a, b = rng.integers(-3, 3, (n, 2)), rng.integers(-3, 3, (n, 2))
        swap = (a[:, 0] > b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] > b[:, 1]))
        rows = np.column_stack((np.where(swap[:, None], b, a), np.where(swap[:, None], a, b)))
        want = np.unique(rows, axis=0).astype(np.int64).reshape(-1, 2, 2)
        got = roadmap._sorted_unique_segments(a, b)
        assert got.dtype == want.dtype and got.shape == want.shape and np.array_equal(got, want)
