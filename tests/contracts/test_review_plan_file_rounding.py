"""Review of issue 17's plan-file writer: rounded_rows is Python's round(x, 6) + 0.0 and _plan_json is
json.dumps(indent=1, allow_nan=False), on the floats most likely to break the shortcuts (near-ties of the
sixth decimal, huge and tiny magnitudes, subnormals, signed zeros, values about 1e9 where the fast
rounding hands over to Python's)."""

from __future__ import annotations

import json
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.plan_file import _plan_json, rounded_rows


def _step(x: float, ulps: int) -> float:
    for _ in range(abs(ulps)):
        x = math.nextafter(x, math.inf if ulps > 0 else -math.inf)
    return x


#: k·10⁻⁶ + 0.5·10⁻⁶ (a decimal tie, as near as a double gets) moved a few ulps either way.
near_ties = st.builds(lambda k, sign, ulps: _step(sign * (k + 0.5) / 1e6, ulps),
                      st.integers(0, 10**15), st.sampled_from([1.0, -1.0]), st.integers(-3, 3))
#: Values about 1e9 (the fast rounding's limit) and 2**52/1e6 (where x·10⁶ loses its fraction).
edges = st.builds(lambda base, ulps: _step(base, ulps),
                  st.sampled_from([1e9, -1e9, 2.0**52 / 1e6, 2.0**53 / 1e6, 0.5e-6, 5e-324, 2.0**-1022]),
                  st.integers(-4, 4))
any_float = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)
special = st.sampled_from([0.0, -0.0, math.inf, -math.inf, math.nan, 1e-320, -1e-320, 1e300, -1e300])
values = st.one_of(near_ties, edges, any_float, special)


def _reference(x: float) -> float:
    return round(x, 6) + 0.0  # the plain writer's _r


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or (a.hex() == b.hex() and type(a) is float)


@settings(max_examples=300, deadline=None)
@given(st.lists(values, min_size=1, max_size=12), st.integers(1, 4))
def test_rounded_rows_is_round_6_bit_for_bit(flat: list[float], width: int) -> None:
    flat = flat + [0.0] * (-len(flat) % width)
    rows = np.array(flat, dtype=float).reshape(-1, width)
    got = rounded_rows(rows)
    want = [[_reference(x) for x in row] for row in rows.tolist()]
    assert len(got) == len(want)
    for g_row, w_row in zip(got, want, strict=True):
        assert len(g_row) == len(w_row)
        assert all(_same(g, w) for g, w in zip(g_row, w_row, strict=True)), (g_row, w_row)


finite = st.one_of(near_ties, edges, st.floats(allow_nan=False, allow_infinity=False),
                   st.sampled_from([0.0, -0.0, 1e-320, 1e300]))
rows = st.lists(st.lists(finite, min_size=1, max_size=3), min_size=1, max_size=4)
rings = st.lists(rows, min_size=1, max_size=3)


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.sampled_from(["samples", "obstacles", "x", "route"]),
                       st.one_of(rows, rings, st.lists(finite, max_size=3), finite,
                                 st.lists(st.one_of(rows, rings), max_size=2)), max_size=4))
def test_plan_json_of_float_rows_and_rings_is_json_dumps(data: dict[str, object]) -> None:
    assert _plan_json(data) == json.dumps(data, indent=1, allow_nan=False)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.lists(st.one_of(st.floats(allow_nan=False, allow_infinity=False), st.integers(-5, 5),
                                   st.booleans(), st.none()), min_size=1, max_size=3),
                min_size=1, max_size=4))
def test_rows_that_are_not_all_floats_are_rendered_as_json(data: list[list[object]]) -> None:
    """Ints, bools and None among the floats (True == 1.0 but renders as true): json's text."""
    assert _plan_json({"rows": data}) == json.dumps({"rows": data}, indent=1, allow_nan=False)  # type: ignore[dict-item]
