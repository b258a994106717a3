"""The plan file's fast writer gives exactly the text and numbers of the plain one (issue 17):
rounded_rows is Python's round(x, 6) (+ 0.0), _plan_json is json.dumps(indent=1, allow_nan=False)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.plan_file import _plan_json, rounded_rows


def _plain(values: np.ndarray) -> list[list[float]]:
    return [[round(x, 6) + 0.0 for x in row] for row in values.tolist()]


@pytest.mark.parametrize("seed", range(4))
def test_rounded_rows_is_pythons_round(seed: int) -> None:
    rng = np.random.default_rng(seed)
    scale = 10.0 ** rng.uniform(-9, 5, (400, 5))
    values = rng.normal(0.0, 1.0, (400, 5)) * scale
    ties = (rng.integers(-10**7, 10**7, (100, 5)) + 0.5) / 1e6  # x·10⁶ at (or next to) a half-integer
    odd = np.array([[0.0, -0.0, 5e-7, -5e-7, 2.5e-6], [1e12, -3e15, np.inf, np.nan, 4096.0000005]])
    values = np.vstack((values, ties, -ties, odd))
    got, want = rounded_rows(values), _plain(values)
    assert [[x.hex() for x in row] for row in got] == [[x.hex() for x in row] for row in want]
    assert all(type(x) is float for row in got for x in row)


finite = st.floats(allow_nan=False, allow_infinity=False)
json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | finite | st.text(max_size=3),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=3), inner, max_size=3),
    max_leaves=30,
)
float_rows = st.lists(st.lists(finite, min_size=1, max_size=3), min_size=1, max_size=4)


@settings(max_examples=150, deadline=None)
@given(st.one_of(json_values, st.lists(float_rows, max_size=4), st.dictionaries(st.text(max_size=2),
                                                                                 st.lists(float_rows),
                                                                                 max_size=2)))
def test_plan_json_is_json_dumps_indent_1(data: object) -> None:
    assert _plan_json(data) == json.dumps(data, indent=1, allow_nan=False)  # type: ignore[arg-type]


def test_plan_json_refuses_what_json_refuses() -> None:
    for bad in ([[float("nan")]], [[[1.0], [float("inf")]]]):
        with pytest.raises(ValueError):
            _plan_json(bad)  # type: ignore[arg-type]
