"""tools/explore_properties.py finds the suite's property tests (and only those), so the sweep that
explores fresh examples covers what the repeatable suite derandomizes."""

from __future__ import annotations

from pathlib import Path

from tools.explore_properties import ROOT, property_files


def test_it_lists_the_files_that_use_given_and_no_others() -> None:
    files = property_files(ROOT / "tests")
    assert "tests/planner/test_planner_plans.py" in files
    for name in files:
        assert "@given" in (ROOT / name).read_text()
    unlisted = [p for p in (ROOT / "tests").rglob("test_*.py") if str(p.relative_to(ROOT)) not in files]
    assert unlisted and all("@given" not in p.read_text() for p in unlisted)


def test_an_empty_folder_is_an_error(tmp_path: Path, capsys) -> None:
    from tools.explore_properties import main

    assert main(["--only", str(tmp_path), "--seeds", "1"]) == 2
    assert "no property tests found" in capsys.readouterr().err
