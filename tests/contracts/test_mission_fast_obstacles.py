"""The mission loader's fast read of a big world's obstacles (create_vc.mission._split_obstacles, issue 17)
gives exactly YAML's data, and leaves every text it cannot read that way to YAML whole."""

from __future__ import annotations

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.errors import InputError
from create_vc.files import parse_yaml
from create_vc.mission import (
    _RINGS_OF_PAIRS,
    _SAFE_LOADER,
    _rings_of_pairs,
    _split_obstacles,
    mission_to_dict,
    parse_mission_text,
)
from tools.bench_plan import hall_mission, random_mission


def _yaml(text: str) -> object:
    """What the mission loader got before the fast read: YAML on the whole text (or its error)."""
    try:
        return parse_yaml(text, "m.yaml", "mission file", _SAFE_LOADER)
    except InputError as error:
        return ("error", str(error))


def _fast(text: str) -> object:
    try:
        return parse_mission_text(text, "m.yaml")
    except InputError as error:
        return ("error", str(error))


@pytest.mark.parametrize("make", [random_mission, hall_mission])
@pytest.mark.parametrize("seed", [1, 2])
def test_safe_dump_worlds_are_read_fast_and_the_same(make, seed: int) -> None:
    text = yaml.safe_dump(mission_to_dict(make(300, seed)))
    assert _split_obstacles(text) is not None
    got, want = _fast(text), _yaml(text)
    assert got == want and repr(got) == repr(want)  # repr: floats, not ints; the same nesting


BASE = yaml.safe_dump(mission_to_dict(random_mission(100, 3)))
FIRST = "  obstacles:\n  - - - "
VARIANTS = {
    "blank line in the block": BASE.replace("\n    - - ", "\n\n    - - ", 1),
    "comment": BASE.replace("obstacles:", "obstacles:  # many", 1),
    "flow pair": BASE.replace(FIRST, "  obstacles:\n  - - [1.0, 2.0]\n    - - ", 1),
    "integer": BASE.replace(FIRST, FIRST + "3\n      - 0.5\n    - - ", 1),
    "exponent": BASE.replace(FIRST, FIRST + "1.0e-05\n      - 0.5\n    - - ", 1),
    "deeper dash": BASE.replace("\n      - ", "\n        - ", 1),
    "second key": BASE + "  obstacles: null\n",
    "obstacles elsewhere": BASE.replace("name: random-100", "name: obstacles"),
    "crlf": BASE.replace("\n", "\r\n"),
    "tab": BASE.replace("      - ", "\t- ", 1),
    "world not last": BASE.replace("start:", "zz: 1\nstart:", 1).replace("world:", "aworld:", 1),
    "anchor": BASE.replace(FIRST, "  obstacles: &a\n  - - - ", 1),
    "key under the block": BASE.replace("\n    - - ", "\n    x: 1\n    - - ", 1),
    "plain scalar after": BASE + "  - - - 1.0\n",
    "two documents": BASE + "---\nname: b\n",
    "no final newline": BASE.rstrip("\n"),
    "broken yaml before": BASE.replace("goal:", "goal: [", 1),
    "broken after": BASE + "  boundary: : :\n",
}


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_anything_else_is_yamls(name: str) -> None:
    text = VARIANTS[name]
    assert text != BASE
    assert _fast(text) == _yaml(text)


# The usual layout's direct read (_rings_of_pairs), against YAML on the whole text.
_coordinate = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False).map(lambda v: float(round(v, 4)))
_rings = st.lists(st.lists(st.tuples(_coordinate, _coordinate).map(list), min_size=1, max_size=8),
                  min_size=1, max_size=12)


@given(_rings, st.sampled_from(["", "  - - - 1.5\n", "  - - 2.5\n", "    - - - 3.5\n", "  x: 1\n", "z: 2\n"]))
@settings(max_examples=60, deadline=None)
def test_rings_of_pairs_are_yamls(rings: list[list[list[float]]], tail: str) -> None:
    data = mission_to_dict(random_mission(30, 1))
    data["world"]["obstacles"] = rings  # type: ignore[index]
    text = yaml.safe_dump(data) + tail
    at = text.index(FIRST) + len("  obstacles:\n")
    block = _RINGS_OF_PAIRS.match(text, at)
    assert block is not None and _rings_of_pairs(block.group()) == rings
    assert repr(_rings_of_pairs(block.group())) == repr(rings)
    got, want = _fast(text), _yaml(text)
    assert got == want and repr(got) == repr(want)
