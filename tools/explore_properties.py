"""Explore the property tests with fresh random examples: every test file that uses hypothesis, under
``--seeds`` random seeds (the suite itself is repeatable: tests/conftest.py derandomizes it).

A failing seed prints pytest's falsifying example; add it as an ``@example`` of its test, fix the code,
and run again. About 1–3 min per seed on a 2-core machine.

    .venv/bin/python tools/explore_properties.py [--seeds 5] [--first 1000] [--only tests/planner]
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def property_files(under: Path) -> list[str]:
    """Test files under ``under`` that use hypothesis's @given."""
    return sorted(str(p.relative_to(ROOT)) for p in under.rglob("test_*.py") if "@given" in p.read_text())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="how many random seeds (default 5)")
    parser.add_argument("--first", type=int, default=None, help="the first seed (default: random)")
    parser.add_argument("--only", type=Path, default=ROOT / "tests", help="a test folder (default tests/)")
    args = parser.parse_args(argv)
    files = property_files(args.only.resolve())
    if not files:
        print(f"{args.only}: no property tests found", file=sys.stderr)
        return 2
    first = random.randrange(1, 10**6) if args.first is None else args.first
    env = {**os.environ, "HYPOTHESIS_PROFILE": "explore"}
    failed = []
    for seed in range(first, first + args.seeds):
        cmd = [sys.executable, "-m", "pytest", *files, "-p", "no:cacheprovider", f"--hypothesis-seed={seed}"]
        result = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
        last = (result.stdout.strip().splitlines() or ["(no output)"])[-1]
        print(f"seed {seed}: {last}", flush=True)
        if result.returncode != 0:
            failed.append(seed)
            print(result.stdout[-6000:], flush=True)
    which = f" ({failed})" if failed else ""
    print(f"{len(files)} files, {args.seeds} seeds: {len(failed)} failed{which}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
