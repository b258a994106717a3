"""files.check_structure's fast tests (issue 17) decide as the plain ones: the deepest bracket nesting
by a running sum over every byte, a long number by the regular expression tried at every digit."""

from __future__ import annotations

import re

from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.errors import InputError
from create_vc.files import MAX_NESTING, MAX_NUMBER_DIGITS, check_structure, nesting_depth

_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"')


def _plain_depth(data: bytes) -> int:
    bare = _STRING.sub(b'""', data)
    depth = best = 0
    for code in bare:
        depth += (code in b"[{") - (code in b"]}")
        best = max(best, depth)
    return best


def _plain_long(text: str) -> bool:
    return re.search(rb"[0-9]{%d,}" % (MAX_NUMBER_DIGITS + 1), _STRING.sub(b'""', text.encode())) is not None


_pieces = st.sampled_from(["[", "]", "{", "}", '"', "\\", "a", " ", "\n", "-", "1", "7" * 150, "é"])


@given(st.lists(_pieces, max_size=60).map("".join))
@settings(max_examples=300, deadline=None)
def test_fast_structure_checks_are_the_plain_ones(text: str) -> None:
    assert nesting_depth(text.encode()) == _plain_depth(text.encode())
    try:
        check_structure(text, "f.yaml", "mission file")
        refused = None
    except InputError as error:
        refused = str(error)
    if _plain_depth(text.encode()) > MAX_NESTING:
        assert refused is not None and "nested" in refused
    elif _plain_long(text):
        assert refused is not None and "digits" in refused
    else:
        assert refused is None


def test_a_long_number_is_found_and_a_quoted_one_is_not() -> None:
    digits = "9" * (MAX_NUMBER_DIGITS + 1)
    for text, refused in ((f"x: {digits}\n", True), (f'x: "{digits}"\n', False),
                          (f"x: {digits[:-1]}\n", False), (f"a: 1\nb: 2.{digits}\n", True)):
        try:
            check_structure(text, "f.yaml", "mission file")
            got = False
        except InputError as error:
            got = True
            assert "line" in str(error) and "digits" in str(error)
        assert got is refused, text
    assert nesting_depth(b"]]}") == 0 and nesting_depth(b'"[[" [') == 1
