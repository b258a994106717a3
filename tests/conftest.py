"""Fixtures shared by the whole suite: the small missions many test files need, fresh for each test."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hypothesis import settings

from create_vc.mission import Robot
from tests.support.missions import PAPER_ROBOT, one_box_mission, write_mission_file

# The suite is repeatable: every run of a property test tries the same examples (derandomize), so a
# failure on CI fails the same way here and a passing tree stays passing. New examples are explored on
# purpose, by tools/explore_properties.py (random seeds) or HYPOTHESIS_PROFILE=explore; what they find
# becomes an @example of its test. The per-test @settings below inherit this profile.
settings.register_profile("repeatable", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))


@pytest.fixture()
def paper_robot() -> Robot:
    """The paper experiment's robot limits (frozen, so one object serves every test)."""
    return PAPER_ROBOT


@pytest.fixture()
def one_box() -> dict[str, Any]:
    """The one-box room mission dict (Create 2, heading 0), a fresh copy the test may edit."""
    return one_box_mission()


@pytest.fixture()
def write_mission(tmp_path: Path) -> Callable[..., Path]:
    """``write_mission(data, name="mission.yaml")``: a mission dict (or YAML text) as a file in tmp_path."""

    def write(data: object, name: str = "mission.yaml") -> Path:
        return write_mission_file(tmp_path, data, name)

    return write
