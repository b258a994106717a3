"""tools/bench_plan: the environment its create-vc runs get."""

from __future__ import annotations


def test_bench_cli_environment_turns_the_bytecode_cache_on(monkeypatch, tmp_path) -> None:
    """The benchmark's create-vc runs get Python's bytecode cache (in a folder of their own) even where
    PYTHONDONTWRITEBYTECODE is set; without a folder the environment is left as it is."""
    from tools.bench_plan import cli_environment

    monkeypatch.setenv("PYTHONDONTWRITEBYTECODE", "1")
    env = cli_environment(tmp_path)
    assert "PYTHONDONTWRITEBYTECODE" not in env and env["PYTHONPYCACHEPREFIX"] == str(tmp_path)
    assert cli_environment(None)["PYTHONDONTWRITEBYTECODE"] == "1"
