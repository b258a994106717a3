"""Every `docs/NAME.md §N` a docstring or comment cites exists in the repository, with that section."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CITE = re.compile(r"docs/([\w.-]+\.md)(?:\s+§\s?(\d+(?:\.\d+)?))?")
HEADING = re.compile(r"^#{2,4}\s+(\d+(?:\.\d+)?)\.?\s", re.MULTILINE)


def _citations() -> list[tuple[Path, str, str | None]]:
    found = []
    for folder in ("create_vc", "firmware_protocol", "tools", "tests"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            if path.resolve() == Path(__file__).resolve():
                continue
            for match in CITE.finditer(path.read_text(encoding="utf-8")):
                found.append((path, match.group(1), match.group(2)))
    return found


def test_the_code_cites_the_docs() -> None:
    cited = {(name, section) for _, name, section in _citations()}
    assert ("oi_notes.md", "2.2") in cited and ("design.md", "5.2") in cited


def test_every_cited_document_and_section_exists() -> None:
    missing = []
    for path, name, section in _citations():
        doc = ROOT / "docs" / name
        if not doc.is_file():
            missing.append(f"{path.relative_to(ROOT)}: docs/{name} does not exist")
            continue
        if section is not None and section not in HEADING.findall(doc.read_text(encoding="utf-8")):
            missing.append(f"{path.relative_to(ROOT)}: docs/{name} has no section {section}")
    assert not missing, "\n".join(missing)


def test_no_reference_points_outside_the_repository() -> None:
    stale = re.compile(r"oi_facts|DESIGN\.md|vc_method_notes")
    hits = [
        f"{path.relative_to(ROOT)}:{n}"
        for folder in ("create_vc", "firmware_protocol", "tools", "tests")
        for path in sorted((ROOT / folder).rglob("*.py"))
        if path.resolve() != Path(__file__).resolve()
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if stale.search(line)
    ]
    assert not hits, hits
