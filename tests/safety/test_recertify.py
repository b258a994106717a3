"""Plans are re-certified when loaded: hand-edited speeds or robot limits are refused with exit 2."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from create_vc.cli import main
from create_vc.cli.run import load_run_input
from create_vc.errors import InputError
from tests.executive.test_executive_simruns import mission_paths, planned

PATHS = mission_paths()
TWO_BOXES = next(p for p in PATHS if "two-boxes" in str(p))
CREATE1 = next(p for p in PATHS if "create1" in str(p))


def cli(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    monkeypatch.setattr(sys, "argv", ["create-vc", *args])
    with pytest.raises(SystemExit) as exit_info:
        main()
    code = exit_info.value.code
    return (0 if code is None else int(code)), capsys.readouterr().err


def _write(tmp_path: Path, name: str, data: dict) -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


@pytest.fixture(scope="module")
def plan_data() -> dict:
    return planned(str(TWO_BOXES))[1]


def _raised_speeds(plan: dict, factor: float) -> dict:
    data = json.loads(json.dumps(plan))
    cap = data["mission"]["robot"]["max_speed"]
    data["samples"] = [[t, x, y, h, min(v * factor, cap)] for t, x, y, h, v in data["samples"]]
    return data


def test_an_unedited_plan_loads(tmp_path: Path, plan_data: dict) -> None:
    run_input = load_run_input(_write(tmp_path, "plan.json", plan_data))
    assert run_input.how == "plan file" and len(run_input.plan.samples) == len(plan_data["samples"])


def test_raised_speeds_are_refused(monkeypatch, capsys, tmp_path: Path, plan_data: dict) -> None:
    data = _raised_speeds(plan_data, 1.3)
    speeds = np.array([row[4] for row in data["samples"]])
    assert speeds.max() <= data["mission"]["robot"]["max_speed"]  # the old load check would pass it
    path = _write(tmp_path, "fast.json", data)
    code, err = cli(monkeypatch, capsys, "run", str(path), "--sim", "--quiet")
    assert code == 2, err
    assert err.count("\n") == 1 and "samples[" in err and str(path) in err


def test_a_raised_embedded_decel_is_refused(monkeypatch, capsys, tmp_path: Path, plan_data: dict) -> None:
    data = json.loads(json.dumps(plan_data))
    assert data["mission"]["robot"]["decel"] == 0.1
    data["mission"]["robot"]["decel"] = 1.0
    # The mission alone edited: the recorded safety model no longer agrees with it.
    path = _write(tmp_path, "decel.json", data)
    code, err = cli(monkeypatch, capsys, "run", str(path), "--sim", "--quiet")
    assert code == 2, err
    assert err.count("\n") == 1 and "decel" in err
    # Edited consistently (the recorded model too): re-certification finds the samples are not its profile.
    data["safety"]["decel_mps2"] = 1.0
    path = _write(tmp_path, "decel_both.json", data)
    code, err = cli(monkeypatch, capsys, "run", str(path), "--sim", "--quiet")
    assert code == 2, err
    assert err.count("\n") == 1 and "not the certified profile" in err


def test_a_raised_decel_with_matching_fast_samples_is_refused(tmp_path: Path, plan_data: dict) -> None:
    """Raise decel and speeds together: the samples still fail the braking margin or the profile."""
    data = _raised_speeds(plan_data, 1.5)
    data["mission"]["robot"]["decel"] = 1.0
    data["safety"]["decel_mps2"] = 1.0  # a consistent edit, or the model's disagreement refuses it first
    with pytest.raises(InputError, match="samples\\["):
        load_run_input(_write(tmp_path, "both.json", data))


def test_mission_option_checks_the_map_now(monkeypatch, capsys, tmp_path: Path, plan_data: dict) -> None:
    path = _write(tmp_path, "plan.json", plan_data)
    same = tmp_path / "same.yaml"
    same.write_text(yaml.safe_dump(plan_data["mission"]))
    code, err = cli(monkeypatch, capsys, "run", str(path), "--sim", "--quiet", "--mission", str(same))
    assert code == 0, err
    # A box now stands on the planned path (at the middle sample): the plan is refused, exit 2.
    moved = json.loads(json.dumps(plan_data["mission"]))
    _, x, y, _, _ = plan_data["samples"][len(plan_data["samples"]) // 2]
    moved["world"]["obstacles"].append([[x - 0.05, y - 0.05], [x + 0.05, y - 0.05], [x + 0.05, y + 0.05]])
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump(moved))
    code, err = cli(monkeypatch, capsys, "run", str(path), "--sim", "--quiet", "--mission", str(changed))
    assert code == 2, err
    assert err.count("\n") == 1 and "changed.yaml" in err and "Traceback" not in err


def test_upload_refuses_an_edited_plan(monkeypatch, capsys, tmp_path: Path) -> None:
    data = _raised_speeds(planned(str(CREATE1))[1], 1.3)
    path = _write(tmp_path, "c1.json", data)
    code, err = cli(monkeypatch, capsys, "upload", str(path), "--dry-run")
    assert code == 2, err
    assert err.count("\n") == 1 and "samples[" in err
