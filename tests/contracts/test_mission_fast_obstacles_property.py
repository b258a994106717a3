"""Property: the mission loader's fast obstacle read (issue 17) gives YAML's data, or its error, on any
mutation of a safe_dump'ed mission: the fast path must agree with PyYAML or step aside."""

from __future__ import annotations

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from create_vc.errors import InputError
from create_vc.files import parse_yaml
from create_vc.mission import _SAFE_LOADER, parse_mission_text

_COORD = st.floats(min_value=-50, max_value=50, allow_nan=False, allow_infinity=False)
_RING = st.lists(st.tuples(_COORD, _COORD).map(list), min_size=3, max_size=6)
_MISSION = st.lists(_RING, min_size=1, max_size=4).map(
    lambda rings: {
        "name": "p",
        "world": {"boundary": [[0.0, 0.0], [9.0, 0.0], [9.0, 9.0], [0.0, 9.0]], "obstacles": rings},
        "start": {"x": 1.0, "y": 1.0, "theta": 0.0},
        "goal": {"x": 8.0, "y": 8.0, "theta": 0.0},
    }
)
#: Pieces of text that change what a line means to YAML (or nothing at all).
_EDITS = st.sampled_from(["", " ", "  ", "- ", "\n", "#", "1", "e5", "-", ".", ":", "x: ", "~", "0x1", "_"])


def _outcome(read, text: str) -> object:
    try:
        return ("data", repr(read(text)))
    except InputError as error:
        return ("error", str(error))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mission=_MISSION, where=st.floats(min_value=0, max_value=1), edit=_EDITS, cut=st.integers(0, 3))
def test_fast_read_agrees_with_yaml_after_any_edit(mission: dict, where: float, edit: str, cut: int) -> None:
    text = yaml.safe_dump(mission)
    at = int(where * len(text))
    text = text[:at] + edit + text[at + cut :]
    want = _outcome(lambda t: parse_yaml(t, "m.yaml", "mission file", _SAFE_LOADER), text)
    got = _outcome(lambda t: parse_mission_text(t, "m.yaml"), text)
    assert got == want
