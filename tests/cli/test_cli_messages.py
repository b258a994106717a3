"""The messages a new user meets: what `create-vc sim` serves, a silent robot's causes, a mismatch with
the sim named directly, a radians-looking heading, missing fields, a plan given to `report`, one
wording for a missing input, no temporary path in a disconnect, the first ETA, the upload remarks."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from create_vc.cli import app
from create_vc.cli.no_answer import LIKELY_CAUSES, explain
from create_vc.cli.sim_registry import SimRecord, find_record, write_record
from create_vc.driver.errors import ConnectionLost, NoAnswer, StreamStalled
from create_vc.errors import DeviceError, InputError

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENT = ROOT / "missions" / "paper_experiment.yaml"
runner = CliRunner()


def cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "COLUMNS": "160"}
    return subprocess.run(
        [sys.executable, "-m", "create_vc", *args], capture_output=True, text=True, timeout=timeout, env=env
    )


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    result = runner.invoke(app, ["plan", str(EXPERIMENT), "--out", str(path)])
    assert result.exit_code == 0, result.output
    return path


def test_sim_announces_what_it_serves_and_a_mismatch_is_named() -> None:
    server = subprocess.Popen(
        [sys.executable, "-m", "create_vc", "sim", "--mission", str(EXPERIMENT)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert server.stdout is not None and server.stderr is not None
        device = server.stdout.readline().rstrip("\n")
        assert device.startswith("/dev/") and " " not in device  # the first stdout line is the path alone
        announce = server.stderr.readline()
        assert "create1" in announce and "57600" in announce and str(EXPERIMENT) in announce
        assert "--model create1" in announce
        record = find_record(device)
        assert record is not None and record.model == "create1" and record.baud == 57600
        # sensors defaults to create2: the message names the sim's model, not only generic causes
        silent = cli("sensors", "--port", device)
        assert silent.returncode == 3
        lines = silent.stderr.strip().splitlines()
        assert len(lines) == 1 and "serving a create1" in lines[0] and "--model create1" in lines[0]
        ok = cli("sensors", "--port", device, "--model", "create1")
        assert ok.returncode == 0, ok.stderr
    finally:
        server.send_signal(signal.SIGINT)
        server.wait(timeout=20)
    assert find_record(device) is None  # removed when serving stops


def test_a_stale_record_is_not_believed() -> None:
    from create_vc.cli.sim_registry import remove_record

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    master, slave = os.openpty()
    try:
        tty = os.ttyname(slave)
        live = write_record(SimRecord(device=tty, model="create1", baud=57600, mission=None, pid=os.getpid()))
        assert find_record(tty) == SimRecord(
            device=tty, model="create1", baud=57600, mission=None, pid=os.getpid()
        )
        write_record(SimRecord(device=tty, model="create1", baud=57600, mission=None, pid=dead.pid))
        assert find_record(tty) is None  # its process is gone
        remove_record(live)
    finally:
        os.close(master)
        os.close(slave)


@pytest.mark.parametrize(
    "error",
    [
        DeviceError("short reply from the robot on /dev/ttyUSB9 to Sensors 100: 0 of 80 bytes within 0.1 s"),
        StreamStalled("no valid sensor frame from the robot on /dev/ttyUSB9 for 45 ms (3 stream periods)"),
        NoAnswer("no answer from the robot on /dev/ttyUSB9 (create2 at 115200 baud)"),
    ],
)
def test_a_silent_robot_always_names_the_causes(error: DeviceError) -> None:
    explained = explain(error, {"port": "/dev/ttyUSB9", "model": "create2", "baud": None})
    text = str(explained)
    assert text.startswith(str(error)) and LIKELY_CAUSES in text
    assert type(explained) is type(error) and explained.exit_code == 3
    for cause in ("model", "baud", "19200", "sleeping", "cable"):
        assert cause in text


def test_other_device_errors_are_left_alone() -> None:
    lost = ConnectionLost("lost the connection to the robot on /dev/ttyUSB9 while reading: gone")
    assert explain(lost, {"port": "/dev/ttyUSB9", "model": "create2"}) is lost


def test_a_heading_that_looks_like_radians_warns_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from create_vc.mission import load_mission

    data = yaml.safe_load(EXPERIMENT.read_text(encoding="utf-8"))
    data["start"]["heading"] = 1.57
    path = tmp_path / "radians.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    mission = load_mission(path)
    assert mission.start.heading_rad == pytest.approx(1.57 * 3.141592653589793 / 180.0)  # still degrees
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "start.heading" in err[0] and "degrees" in err[0] and "write 90" in err[0]
    data["start"]["heading"] = 90
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    load_mission(path)
    assert capsys.readouterr().err == ""


def test_missing_required_fields_are_named_together(tmp_path: Path) -> None:
    from create_vc.mission import load_mission

    data = yaml.safe_load(EXPERIMENT.read_text(encoding="utf-8"))
    for key in ("radius", "accel", "min_turn_radius"):
        del data["robot"][key]
    path = tmp_path / "incomplete.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(InputError) as info:
        load_mission(path)
    assert "missing required fields: radius, accel, min_turn_radius" in str(info.value)


def test_report_explains_a_plan_file(plan_file: Path) -> None:
    result = cli("report", str(plan_file))
    assert result.returncode == 2
    line = result.stderr.strip()
    assert "\n" not in line and "not JSON" not in line
    assert "plan file, not a run log" in line and "--log" in line


def test_one_wording_for_a_missing_input(tmp_path: Path) -> None:
    missing = tmp_path / "nothing.yaml"
    planned = cli("plan", str(missing))
    driven = cli("run", str(missing), "--sim")
    for result in (planned, driven):
        assert result.returncode == 2
        assert re.search(r"cannot read the mission .*\(no such file or directory\)", result.stderr), (
            result.stderr
        )


def test_a_disconnect_names_no_temporary_file(plan_file: Path) -> None:
    result = cli("run", str(plan_file), "--sim", "--quiet", "--sim-opts", "disconnect_at=3")
    assert result.returncode == 3
    assert "lost the connection" in result.stderr and "the simulator" in result.stderr
    assert "create-vc-sim-" not in result.stderr and "/tmp" not in result.stderr


def test_the_first_eta_is_the_plan_time(plan_file: Path) -> None:
    plan_time = json.loads(plan_file.read_text(encoding="utf-8"))["travel_time"]
    result = cli("run", str(plan_file), "--sim")
    assert result.returncode == 0, result.stderr
    first = next(line for line in result.stderr.splitlines() if "ETA" in line)
    eta = float(re.search(r"ETA ([\d.]+) s", first).group(1))  # type: ignore[union-attr]
    assert eta == pytest.approx(plan_time, abs=0.15)


def test_upload_printout_explains_the_odd_rows(plan_file: Path) -> None:
    result = runner.invoke(app, ["upload", str(plan_file), "--dry-run"])
    assert result.exit_code == 0, result.output
    rows = result.output.splitlines()
    first_move = next(r for r in rows if re.search(r"Drive [1-9]\d* mm/s, radius straight", r))
    assert "from rest: the wheels ramp to it at the firmware's own rate" in first_move
    wait = next(r for r in rows if "Wait Angle" in r)
    assert "turn in place of" in wait and "the plan turns" in wait
    speeds = next(r for r in rows if r.startswith("speeds:"))
    assert "accel 0.1" in speeds and "--firmware-accel" in speeds
