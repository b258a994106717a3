"""certify.sorted_unique gives np.unique's array (issue 17: np.unique imports numpy.ma at a CLI start)."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from create_vc.planner.certify import sorted_unique


@given(st.lists(st.integers(min_value=-5, max_value=300), max_size=600))
def test_sorted_unique_is_np_unique(values: list[int]) -> None:
    # Small ranges make repeats common, as in certify's indices (the worst points and an even spread).
    a = np.asarray(values, dtype=np.intp)
    got = sorted_unique(a)
    want = np.unique(a)
    assert got.dtype == want.dtype
    assert got.tolist() == want.tolist()


def test_sorted_unique_leaves_its_input() -> None:
    a = np.array([3, 1, 3, 2, 1], dtype=np.intp)
    assert sorted_unique(a).tolist() == [1, 2, 3]
    assert a.tolist() == [3, 1, 3, 2, 1]
