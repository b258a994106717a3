"""Review of issue 17's shortcut estimate (hypothesis): quick_time equals the plain estimate of
tests/planner/test_shortcut_estimate.py (one piece at a time on a fresh field, braking.stoppable_speed,
max_velocity_profile and profile_times) to the last bit on random polylines in the paper's room: smooth
walks, sharp zigzags (stop-and-turn corners), walks through the blocks and out of the room, with and
without a start heading, and with the shared field's cache warmed by earlier polylines."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import event, given, settings
from hypothesis import strategies as st

from create_vc.errors import PlanningError
from create_vc.planner.shortcut import quick_time
from tests.planner.test_shortcut_estimate import LAGGY, ROBOT, _field, _reference_time

_SHARED = {robot: _field(robot) for robot in (ROBOT, LAGGY)}  # caches and batches shared across examples

# Mostly in the free band over the top block (y 2.8-4.6) and the corridor at y = 2, where clearance sets
# the speed; the wide steps cross walls and leave the room (the estimate's inf).
step = st.one_of(st.tuples(st.floats(-0.6, 0.6), st.floats(-0.25, 0.25)),
                 st.tuples(st.floats(-0.9, 0.9), st.floats(-0.9, 0.9)))
start = st.one_of(st.tuples(st.floats(0.3, 4.7), st.floats(3.0, 4.3)),
                  st.tuples(st.floats(0.4, 1.0), st.just(2.0)))
walk = st.tuples(start, st.lists(step, min_size=1, max_size=9))


def _outcome(estimate) -> float | str:
    try:
        return float(estimate())
    except PlanningError as error:
        return str(error)


@settings(max_examples=150, deadline=None)
@given(walk, st.sampled_from([ROBOT, LAGGY]), st.one_of(st.none(), st.floats(-math.pi, math.pi)),
       st.booleans())
def test_quick_time_is_the_plain_estimate_on_random_walks(start_steps, robot, heading, shared: bool) -> None:
    start, steps = start_steps
    pts = np.vstack((np.array(start), np.array(start) + np.cumsum(np.array(steps, dtype=float), axis=0)))
    field_ = _SHARED[robot] if shared else _field(robot)
    want = _outcome(lambda: _reference_time(pts, robot, heading))
    got = _outcome(lambda: quick_time(pts, field_, robot, heading))
    assert got == want
    if isinstance(want, float) and math.isfinite(want):
        event("finite estimate")
