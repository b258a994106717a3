"""Review of issue 17's fast obstacle read (mission._split_obstacles): it must give PyYAML's data (or let
PyYAML give its error) on layouts safe_dump makes with other settings, on worlds with keys in any order
and keys after the obstacles, and after edits aimed at its line-based reading: YAML's other line breaks
(NEL, LINE and PARAGRAPH SEPARATOR), nested dashes with negative numbers, -0.0, long numbers, exponents,
indentation changes, several edits at once."""

from __future__ import annotations

import math

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from create_vc.errors import InputError
from create_vc.files import parse_yaml
from create_vc.mission import _SAFE_LOADER, _split_obstacles, parse_mission_text


def _outcome(read, text: str) -> object:
    try:
        return ("data", repr(read(text)))  # repr: -0.0 and 0.0, 1.0 and 1, nesting all tell apart
    except InputError as error:
        return ("error", str(error))


def _agree(text: str) -> None:
    want = _outcome(lambda t: parse_yaml(t, "m.yaml", "mission file", _SAFE_LOADER), text)
    got = _outcome(lambda t: parse_mission_text(t, "m.yaml"), text)
    assert got == want, text


_COORD = st.one_of(st.floats(-1e6, 1e6, allow_nan=False),
                   st.sampled_from([-0.0, 0.0, 1e-7, -1e-300, 123456789.5]))
_RING = st.lists(st.tuples(_COORD, _COORD).map(list), min_size=1, max_size=4)
_WORLD_KEYS = st.permutations(["boundary", "obstacles", "note"])


def _mission(rings: list[list[list[float]]], order: list[str]) -> dict[str, object]:
    parts = {"boundary": [[0.0, 0.0], [9.0, 0.0], [9.0, 9.0]], "obstacles": rings, "note": "n"}
    return {"name": "p", "world": {k: parts[k] for k in order}, "start": {"x": 1.0, "y": 1.0, "theta": 0.0},
            "goal": {"x": 8.0, "y": 8.0}}


@settings(max_examples=150, deadline=None)
@given(st.lists(_RING, min_size=1, max_size=3), _WORLD_KEYS, st.sampled_from([None, 2, 3, 4]),
       st.booleans(), st.sampled_from([None, 8, 30]))
def test_any_safe_dump_layout_and_key_order_reads_as_yaml(rings, order, indent, sort_keys, width) -> None:
    text = yaml.safe_dump(_mission(rings, order), indent=indent, sort_keys=sort_keys, width=width)
    _agree(text)
    plain = all("e" not in repr(x) for ring in rings for xy in ring for x in xy)  # (exponents go to YAML)
    if indent in (None, 2) and plain:
        assert _split_obstacles(text) is not None  # the fast read was taken, keys after it or not


#: Edits aimed at the line reading: YAML's other line breaks, dashes and signs, numbers it reads otherwise.
_EDITS = st.sampled_from([
    "\u2028", "\u2029", "\x85", "\x0c", "\v", "\u2028  - 5.0\n", "\x85    - 5.0", "- - -1.0\n",
    "  - - -1.0\n", "-0.0", "-", "- ", "  ", " ", "\n", "\n  x: 1\n", "\nx: 1\n", "\n  obstacles:\n",
    "world:\n", "1" * 30 + ".5",
    "e5", "E-3", "_", ".", ":", "0", "00", "9" * 400 + ".0", "\ufeff", "\n...\n", "\n---\n", "~", "é",
])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_RING, min_size=1, max_size=3), _WORLD_KEYS,
       st.lists(st.tuples(st.floats(0, 1), _EDITS, st.integers(0, 2)), min_size=1, max_size=3))
def test_edits_aimed_at_the_line_reading_give_yamls_data_or_error(rings, order, edits) -> None:
    text = yaml.safe_dump(_mission(rings, order))
    for where, edit, cut in edits:
        at = int(where * len(text))
        text = text[:at] + edit + text[at + cut :]
    _agree(text)


@pytest.mark.parametrize("text", [
    "world:\n  obstacles:\n  - - - -1.0\n      - -0.0\n    - - 2.5\n      - 3.0\n",
    "world:\n  obstacles:\n  - - - -1.0\n  - - -1.0\n",
    "world:\n  obstacles:\n  - - - 1.0\n      - 2.0\n  boundary:\n  - - 0.0\n    - 1.0\n",
    "world:\n  obstacles:\n  - - - 1.0\n      - 2.0\n" + "start:\n  x: 1.0\n",
    "world:\n  obstacles:\n  - - - " + "7" * 300 + ".25\n",  # inf as YAML reads it (float of the digits)
    "world:\n  obstacles:\n  - - - 1.0\n      - 2.0\n\u2028  - - - 5.0\n",  # YAML: a line break; more items
    "world:\n  obstacles:\n  - - - 1.0\n\x85      - 2.0\n",
    "world:\n  obstacles:\n  - - - 1.0\n      - 2.0\n\u2029x: 1\n",
    "world:\n  a: 1\u2028b:\n  obstacles:\n  - - - 1.0\n",  # YAML's b: holds the obstacles
    "world:\u2028  obstacles:\n  - - - 1.0\n",
    "world:\n  obstacles:\n  - - - 1.0\n    - - 2.0\n  - 3.0\n",
    "world:\n  obstacles:\n  - - - 1.0\n        - 2.0\n",  # a "- " at a column no sequence has
    "world:\n  obstacles:\n    - - - 1.0\n",
    "world:\n  obstacles:\n  - - - 1.0\n  -  2.0\n",
    "world:\n  obstacles:\n  - - - 1.0\n  x\n",
    "world:\n  obstacles:\n  - - - 1.0\n   y: 2\n",
    "world:\n  obstacles:\n  - - - 1.0",  # no final line break
    "world:\n  obstacles:\n  - - - 1.0\n      - 2.0\nworld:\n  boundary: 1\n",  # the second world wins
    "world:\n  boundary: 1\nworld:\n  obstacles:\n  - - - 1.0\n",
])
def test_tricky_texts_read_as_yaml(text: str) -> None:
    _agree(text)


def test_the_fast_read_keeps_the_sign_of_zero_and_long_numbers() -> None:
    text = "world:\n  obstacles:\n  - - - -0.0\n      - " + "1" * 25 + ".5\n"
    split = _split_obstacles(text)
    assert split is not None
    value = split[1][0][0]
    assert math.copysign(1.0, value[0]) == -1.0 and value[1] == float("1" * 25 + ".5")
    _agree(text)
