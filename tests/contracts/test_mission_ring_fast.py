"""FieldChecker.ring's fast path (issue 17) gives the vertices, or the error, of the vertex-by-vertex
reading: every point through point(), repeats of the vertex before dropped one at a time."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.errors import InputError
from create_vc.mission import FieldChecker

_check = FieldChecker("m.yaml")


def _plain_ring(value: object) -> object:
    if not isinstance(value, (list, tuple)):
        return "error"
    try:
        points = [_check.point(p, f"w[{i}]") for i, p in enumerate(value)]
    except InputError as error:
        return ("error", str(error))
    ring: list[tuple[float, float]] = []
    for p in points:
        if not ring or p != ring[-1]:
            ring.append(p)
    if len(ring) > 1 and ring[0] == ring[-1]:
        ring.pop()
    return tuple(ring) if len(ring) >= 3 else ("error", "few")


def _ring(value: object) -> object:
    try:
        return _check.ring(value, "w")
    except InputError as error:
        return "error" if "expected a list" in str(error) else (
            ("error", "few") if "distinct vertices" in str(error) else ("error", str(error)))


# Few distinct values, so repeated and closing vertices are common; some non-float or non-finite ones.
_FLOATS = [0.0, -0.0, 1.0, 2.5, -3.0]
_number = st.one_of(st.sampled_from(_FLOATS), st.sampled_from([1, True, math.inf, math.nan, "1.0"]))
_vertex = st.one_of(st.lists(_number, min_size=2, max_size=2), st.lists(_number, max_size=3),
                    st.tuples(_number, _number))


@given(st.lists(st.lists(st.sampled_from(_FLOATS), min_size=2, max_size=2), max_size=9))
@settings(max_examples=300, deadline=None)
def test_pairs_of_floats_give_the_plain_ring(value: list[list[float]]) -> None:
    got, want = _ring(value), _plain_ring(value)
    assert got == want and repr(got) == repr(want)  # repr: -0.0 stays -0.0


@given(st.lists(_vertex, max_size=7))
@settings(max_examples=300, deadline=None)
def test_any_vertices_give_the_plain_ring_or_its_error(value: list[object]) -> None:
    got, want = _ring(value), _plain_ring(value)
    assert got == want and repr(got) == repr(want)
