"""Early warning and re-planning end to end on the simulator: a box the mission does not know about.

A straight corridor mission (planned here) with an unmapped box on the route: with re-planning the
robot reaches the goal on both models; without it the run stops (exit 1) before or at the box; a cliff
is never re-planned. Checks come from the simulator's ground truth (its trace and final pose), not from
the executive's own figures.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import serial
import yaml

from create_vc.braking import braking_distance
from create_vc.driver import Create
from create_vc.executive import ReferencePath, execute
from create_vc.executive.early_warning import EarlyWarning, KnownMap, WarningConfig, off_path_bound_mps
from create_vc.executive.executive import RunResult, start_pose
from create_vc.executive.replan import ReplanConfig, Replanner, bump_shape
from create_vc.executive.telemetry import RunLog
from create_vc.mission import load_mission
from create_vc.plan_file import plan_file_of
from create_vc.planner import plan_mission
from create_vc.planner.workspace import Workspace
from firmware_protocol.robot_spec import robot_spec
from tests.support.missions import robot_dict

BOX = (1.85, 1.05, 2.15, 1.35)  # 0.3 m square on the route y = 1.2


def corridor(tmp_path: Path, model: str) -> Path:
    mission = {
        "name": "corridor",
        "robot": {
            "model": model,
            "radius": 0.17,
            "max_speed": 0.5,
            "accel": 0.3,
            "decel": 0.3,
            "min_turn_radius": 0.3,
        },
        "world": {"boundary": [[0, 0], [4, 0], [4, 2.4], [0, 2.4]]},
        "start": {"x": 0.4, "y": 1.2, "heading": 0},
        "goal": {"x": 3.6, "y": 1.2},
    }
    path = tmp_path / f"corridor-{model}.yaml"
    path.write_text(yaml.safe_dump(mission))
    return path


class Run:
    def __init__(self, result: RunResult, sim: object, mission: object, events: list[dict]) -> None:
        self.result, self.sim, self.mission, self.events = result, sim, mission, events

    def contact_speeds(self) -> list[float]:
        """The body's true speed just before each contact began (m/s)."""
        trace = self.sim.trace  # type: ignore[attr-defined]
        return [
            trace[i - 1].speed_mps
            for i in range(1, len(trace))
            if trace[i].in_contact and not trace[i - 1].in_contact
        ]

    def goal_error(self) -> float:
        truth = self.sim.truth  # type: ignore[attr-defined]
        goal = self.mission.goal  # type: ignore[attr-defined]
        return math.hypot(truth.x_m - goal.x_m, truth.y_m - goal.y_m)

    def worst_known_braking_violation(self) -> float:
        """max over the true trace of d(true speed) − clearance to the *known* map (walls only here)."""
        trace = self.sim.trace  # type: ignore[attr-defined]
        xy = np.array([[r.x_m, r.y_m] for r in trace])
        v = np.array([max(r.speed_mps, 0.0) for r in trace])
        robot = self.mission.robot  # type: ignore[attr-defined]
        clearance = Workspace.from_mission(self.mission).clearance(xy)  # type: ignore[arg-type]
        return float(np.max(braking_distance(v, robot.decel_mps2, robot.reaction_time_s) - clearance))


def drive(
    path: Path,
    model: str,
    *,
    replan: bool,
    sim_opts: str = "",
    boxes=(BOX,),
    interrupt_backing=False,
    config: ReplanConfig | None = None,
    warning: WarningConfig | None = None,
) -> Run:
    mission = load_mission(path)
    plan = replace(plan_file_of(plan_mission(mission), str(path)), mission=mission)
    ref = ReferencePath.from_plan(plan)
    heading = math.degrees(start_pose(mission, ref).heading_rad)
    opts = "".join(f"&box={','.join(map(str, b))}" for b in boxes) + (f"&{sim_opts}" if sim_opts else "")
    url = f"createsim://?model={model}&mission={path}&seed=1&start={mission.start.x_m},{mission.start.y_m},{heading}{opts}"
    port = serial.serial_for_url(url, baudrate=robot_spec(model).default_baud, timeout=0.1)
    create = Create(port, model)

    events: list[dict] = []

    class Log(RunLog):
        def write(self, kind: str, **fields: object) -> None:
            if kind == "event":
                events.append(dict(fields))

    def interrupted() -> str | None:  # a signal that arrives while the robot backs off
        backing = port.sim.physics.target_left < 0.0 and port.sim.physics.target_right < 0.0
        return "stopped by signal SIGTERM" if interrupt_backing and backing else None

    with Log(None) as log:
        watch = EarlyWarning.for_mission(mission, model, log=log, config=warning)
        replanner = Replanner(mission, plan, watch, config or ReplanConfig(), log) if replan else None
        result = execute(
            create,
            ref,
            mission,
            clearance_at=Workspace.from_mission(mission).clearance_at,
            log=log,
            watch=watch,
            replanner=replanner,
            interrupted=interrupted,
        )
    return Run(result, port.sim, mission, events)


@pytest.mark.slow
@pytest.mark.parametrize("model", ["create1"])  # Create 2: test_a_box_seen_again_is_merged_into_one_shape...
def test_an_unmapped_box_on_the_route_is_driven_around_with_replan(tmp_path: Path, model: str) -> None:
    run = drive(corridor(tmp_path, model), model, replan=True)
    assert run.result.exit_code == 0, run.result.message()
    assert run.goal_error() < 0.05  # the true pose, after the bump's wheel slip and the detour
    replans = [e for e in run.events if e.get("event") == "replan"]
    assert 1 <= len(replans) <= ReplanConfig().max_replans
    first = replans[0]
    assert first["obstacles"] and first["plan_time"] > 0 and len(first["samples"]) > 10
    # The obstacle added overlaps the real box: it was seen where it is.
    from shapely.geometry import Polygon, box

    added = Polygon(first["obstacles"][0])
    assert added.intersects(box(*BOX))
    assert run.worst_known_braking_violation() <= 0.01
    assert first["seen"]["stop"] == "bump"  # Create 1 has no sensor ahead: the bumper finds the box


def test_without_replan_an_unmapped_box_stops_the_run_before_contact_on_create2(tmp_path: Path) -> None:
    run = drive(corridor(tmp_path, "create2"), "create2", replan=False)
    assert run.result.exit_code == 1 and run.result.stop_code == "obstacle"
    assert "unmapped obstacle ahead" in run.result.message()
    assert run.contact_speeds() == []  # stopped before the box
    truth = run.sim.truth  # type: ignore[attr-defined]
    # The wheels still spin down (Passive, target 0) at the motors' limit (robot_spec's wheel accel, which
    # the simulator's motors use): the faster wheel stops short of the box.
    accel = robot_spec("create2").wheel_accel_mps2
    fastest = max(abs(truth.left_mps), abs(truth.right_mps))
    assert truth.x_m + 0.17 + fastest**2 / (2 * accel) < BOX[0]


def test_a_signal_while_backing_off_stops_the_run(tmp_path: Path) -> None:
    run = drive(corridor(tmp_path, "create2"), "create2", replan=True, interrupt_backing=True)
    assert run.result.exit_code == 1 and run.result.stop_code == "interrupted"
    assert "SIGTERM" in run.result.message()
    assert not [e for e in run.events if e.get("event") == "replan"]  # it never re-planned
    assert run.sim.physics.target_left == run.sim.physics.target_right == 0.0  # type: ignore[attr-defined]


def test_a_cliff_is_never_replanned(tmp_path: Path) -> None:
    run = drive(corridor(tmp_path, "create2"), "create2", replan=True, sim_opts="cliff_at=2.0", boxes=())
    assert run.result.exit_code == 1 and run.result.stop_code == "cliff"
    assert not [e for e in run.events if e.get("event") == "replan"]


def test_a_box_beside_the_route_only_slows_the_robot(tmp_path: Path) -> None:
    # 4 cm of floor between the box and the robot's side as it passes: seen, not on the way.
    side = (1.6, 1.2 - 0.17 - 0.04 - 0.3, 2.4, 1.2 - 0.17 - 0.04)
    run = drive(corridor(tmp_path, "create2"), "create2", replan=False, boxes=(side,))
    assert run.result.exit_code == 0, run.result.message()
    warnings = [e for e in run.events if e.get("event") == "early_warning"]
    assert warnings and not any(e["on_path"] for e in warnings)
    trace = run.sim.trace  # type: ignore[attr-defined]
    beside = [r.speed_mps for r in trace if side[0] + 0.1 <= r.x_m <= side[2] - 0.1]
    # Beside the path a Create 2 is capped below v_off (early_warning.py; tests/executive/test_offpath_cap.py)
    assert beside and max(beside) <= off_path_bound_mps("create2", WarningConfig())


def test_known_walls_are_explained_and_a_bump_shape_covers_the_pressed_side(tmp_path: Path) -> None:
    mission = load_mission(corridor(tmp_path, "create2"))
    warning = EarlyWarning(EarlyWarning.for_mission(mission, "create2").model, 0.17, KnownMap(mission))
    # Right sensor (bit 5) firing 5 cm off the bottom wall: explained by the map; the same by the top
    # wall's side with the left sensor, far from it: unmapped.
    near_wall = (1.0, 0.17 + 0.05, 0.0)
    assert warning.sightings({45: 0b100000, 51: 300}, near_wall) == ()
    sightings = warning.sightings({45: 0b000001, 46: 300}, near_wall)
    assert [s.sensor for s in sightings] == ["left"]
    shape = bump_shape((1.0, 1.2, 0.0), "bump (left bumper)", 0.17, ReplanConfig())
    assert shape.contains(Polygon_point(1.0 + 0.25 * math.cos(0.8), 1.2 + 0.25 * math.sin(0.8)))
    assert not shape.contains(Polygon_point(1.0 + 0.25 * math.cos(-0.8), 1.2 + 0.25 * math.sin(-0.8)))


def Polygon_point(x: float, y: float):  # noqa: N802 - a shapely Point, named apart from the XY alias
    from shapely.geometry import Point

    return Point(x, y)


@pytest.mark.slow
def test_cli_replan_logs_each_replan_and_the_report_draws_them(monkeypatch, capsys, tmp_path: Path) -> None:
    from tests.cli.test_cli_run_commands import cli

    path = corridor(tmp_path, "create2")
    box = "box=" + ",".join(map(str, BOX))
    log = tmp_path / "run.jsonl"
    code, out, err = cli(
        monkeypatch,
        capsys,
        "run",
        str(path),
        "--sim",
        "--quiet",
        "--sim-opts",
        box,
        "--replan",
        "--log",
        str(log),
    )
    assert code == 0, err
    assert "goal reached" in out
    png = tmp_path / "report.png"
    code, out, err = cli(monkeypatch, capsys, "report", str(log), "--plot", str(png))
    assert code == 0, err
    assert "re-plans               1" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # No re-plan allowed: the stop for the box ends the run in one line, exit 1.
    code, out, err = cli(
        monkeypatch,
        capsys,
        "run",
        str(path),
        "--sim",
        "--quiet",
        "--sim-opts",
        box,
        "--replan",
        "--max-replans",
        "0",
    )
    assert code == 1 and err.count("\n") == 1 and "no re-plan left" in err
    code, out, err = cli(monkeypatch, capsys, "run", str(path), "--sim", "--replan", "--max-replans", "-1")
    assert code == 2 and "--max-replans" in err


@pytest.mark.parametrize(
    ("model", "baud", "expected_extra"),
    [
        ("create2", 115200, (45, 46, 47, 48, 49, 50, 51)),
        ("create2", 19200, ()),
        ("create1", 57600, (8, 27)),
        ("create1", 19200, (8, 27)),
    ],
)
def test_the_stream_carries_the_proximity_packets_where_the_baud_allows(model, baud, expected_extra) -> None:
    from create_vc.driver.create import DEFAULT_STREAM_IDS, SMALL_STREAM_IDS
    from create_vc.driver.stream_reader import stream_budget_bytes
    from firmware_protocol import Model, frame_size

    class FakeCreate:  # the two driver methods stream_ids uses, on the real stream sets and sizes
        default_stream_ids = (
            DEFAULT_STREAM_IDS[Model(model)]
            if frame_size(Model(model), list(DEFAULT_STREAM_IDS[Model(model)])) <= stream_budget_bytes(baud)
            else SMALL_STREAM_IDS[Model(model)]
        )

        def fits_stream(self, ids) -> bool:
            return frame_size(Model(model), list(ids)) <= stream_budget_bytes(baud)

    mission = load_mission(Path(__file__).resolve().parents[2] / "missions" / "paper_experiment.yaml")
    ids = EarlyWarning.for_mission(mission, model).stream_ids(FakeCreate())
    assert FakeCreate().fits_stream(ids)  # never over the 15 ms budget (28 bytes at 19200)
    assert set(expected_extra) <= set(ids)
    if model == "create2" and baud == 19200:
        assert 45 not in ids  # 27 + 2 bytes would not fit: no light bumps at 19200


def _warning_step(tmp_path: Path, values: dict[int, int], config: WarningConfig | None = None):
    """One loop step at s = 1 m of the corridor plan, driving at 0.3 m/s, through the early warning."""
    from types import SimpleNamespace

    from create_vc.executive.controller import Command, LoopState, StepResult

    mission = load_mission(corridor(tmp_path, "create2"))
    ref = ReferencePath.from_plan(plan_file_of(plan_mission(mission), "corridor"))
    warning = EarlyWarning.for_mission(mission, "create2", config=config)
    x, y, heading, _ = ref.at(1.0)
    state = LoopState(phase="track", s_m=1.0, speed_mps=0.3, sent_mps=0.3, travelled_m=1.0)
    result = StepResult(state, Command("drive", 0.3), {"t": 5.0, "v_cmd": 0.3})
    return warning.apply(values, (x, y, heading), result, SimpleNamespace(ref=ref))


def test_a_light_bump_signal_straight_ahead_stops_the_robot_with_stop_on_signal(tmp_path: Path) -> None:
    # center left (packet 48) reads 300, no bit: an obstacle within the signal's reach straight ahead.
    signal_ahead = {45: 0, 46: 0, 47: 0, 48: 300, 49: 0, 50: 0, 51: 0}
    stopped = _warning_step(tmp_path, signal_ahead, WarningConfig(stop_on_signal=True))
    assert stopped.fault is not None and stopped.fault.code == "obstacle"
    assert stopped.command.kind == "stop"
    # Without stop_on_signal (the default) only the bit stops it: the signal caps the speed.
    capped = _warning_step(tmp_path, signal_ahead)
    assert capped.fault is None and capped.command.speed_mps == pytest.approx(0.1)
    bit = _warning_step(tmp_path, {**signal_ahead, 45: 1 << 2})
    assert bit.fault is not None and bit.fault.code == "obstacle"


def test_with_stop_on_signal_a_diagonal_signal_alone_slows_but_its_bit_stops(tmp_path: Path) -> None:
    # front right (packet 50, bit 4) looks 38° off the heading: the far end of its signal's reach lies
    # (0.17 + 0.16)·sin 38° = 0.20 m off the path, outside the corridor (0.17 + 0.02 m): not on the way.
    diagonal = {45: 0, 46: 0, 47: 0, 48: 0, 49: 0, 50: 300, 51: 0}
    # (the 0.1 m/s cap of before: off-path sightings now have a higher one, test_offpath_cap.py)
    slowed = _warning_step(tmp_path, diagonal, WarningConfig(stop_on_signal=True, off_path_cap=False))
    assert slowed.fault is None and slowed.command.speed_mps == pytest.approx(0.1)
    # Its bit (reach 0.10 m): the likely point, (0.17 + 0.05)·sin 38° = 0.14 m off the path, is in it.
    stopped = _warning_step(tmp_path, {**diagonal, 45: 1 << 4})
    assert stopped.fault is not None and stopped.fault.code == "obstacle"


def test_back_off_is_short_after_a_sighting_and_stops_short_of_what_is_behind(tmp_path: Path) -> None:
    from create_vc.mission import World

    mission = load_mission(corridor(tmp_path, "create2"))
    replanner = Replanner(mission, replace(plan_file_of(plan_mission(mission), "corridor"), mission=mission))
    cfg = replanner.config
    pose = (1.0, 1.2, 0.0)  # 1.03 m of open floor behind the robot's rim (walls 1.03 m to each side)
    assert replanner._clear_rear(pose, mission, 0.05, mission, cfg.sighting_back_off_m) == pytest.approx(0.05)
    assert replanner._clear_rear(pose, mission, 0.05, mission, 0.10) == pytest.approx(0.10)  # least_m kept
    # A box 8 cm behind the rim: backing closes in on it; it stops while the rim keeps 2 cm (one 1 cm
    # step of the search) and before the wanted start clearance (margin + 5 cm) is reached.
    behind = ((0.60, 1.0), (0.75, 1.0), (0.75, 1.4), (0.60, 1.4))
    boxed = replace(mission, world=World(mission.world.boundary, (behind,)))
    d = replanner._clear_rear(pose, boxed, 0.05, boxed, cfg.sighting_back_off_m)
    assert 0.0 < d < 0.08 and (pose[0] - d - 0.17) - 0.75 >= cfg.rear_clearance_m - 0.01


def test_a_sighting_shape_reaches_depth_m_along_the_axis_and_widen_m_to_its_sides(tmp_path: Path) -> None:
    from create_vc.executive.early_warning import Detection, Sighting
    from create_vc.executive.replan import sighting_shape

    mission = load_mission(corridor(tmp_path, "create2"))
    warning = EarlyWarning.for_mission(mission, "create2")
    # A sensor on the rim at (1.17, 1.2) looking along +x, its cone ±10° out to 0.16 m.
    near, reach, half = (1.17, 1.2), 0.16, math.radians(10.0)
    cone = (near, *((1.17 + reach * math.cos(a), 1.2 + reach * math.sin(a)) for a in (-half, 0.0, half)))
    warning.last = Detection(1.0, (1.0, 1.2, 0.0), (Sighting("center", 300, False, near, (1.33, 1.2), cone),))
    plain = sighting_shape(warning, 0.2)
    wide = sighting_shape(warning, 0.2, 0.08)
    assert plain is not None and wide is not None
    deep, beside = Polygon_point(1.17 + 0.16 + 0.19, 1.2), Polygon_point(1.17 + 0.16, 1.2 + 0.028 + 0.07)
    assert plain.contains(deep) and not plain.contains(beside)
    assert wide.contains(deep) and wide.contains(beside)


def _shoelace(points: list[tuple[float, float]]) -> float:
    """The area of a simple polygon from its vertices in order (computed here, not by shapely)."""
    return (
        abs(
            sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(points, points[1:] + points[:1], strict=True))
        )
        / 2.0
    )


def test_a_shape_touching_one_added_before_replaces_both_by_their_convex_hull(tmp_path: Path) -> None:
    from shapely.geometry import Polygon, box

    mission = load_mission(corridor(tmp_path, "create2"))
    replanner = Replanner(mission, replace(plan_file_of(plan_mission(mission), "corridor"), mission=mission))
    first = box(2.0, 1.3, 2.2, 1.5)
    replanner._add(first, 0.04)
    robot = (1.6, 1.0, 0.0)  # the robot's disc stays 0.2 m clear of both squares
    # A second square 2 cm to the right and 10 cm up: merged, in place of the first, with its margin.
    second = box(2.22, 1.4, 2.4, 1.6)
    hull, absorbed, credit = replanner._merge(second, robot)
    assert absorbed == [0] and credit == pytest.approx(0.04)
    corners = [(2.0, 1.3), (2.2, 1.3), (2.4, 1.4), (2.4, 1.6), (2.22, 1.6), (2.0, 1.5)]  # the hull, by hand
    assert hull.area == pytest.approx(_shoelace(corners), abs=1e-9)
    assert hull.area > first.area + second.area  # the gap between them is filled
    replanner._add(hull, credit, absorbed)
    assert len(replanner.added) == 1 and replanner.credits_m == [pytest.approx(0.04)]
    assert Polygon(replanner.added[0]).area == pytest.approx(hull.area, abs=1e-4)
    # The planned shape is the hull eroded by that margin (÷√2, see _eroded): smaller, inside it.
    planned = Polygon(replanner.planned_shapes[0])
    assert planned.area < hull.area and hull.buffer(1e-6).contains(planned)
    # 20 cm away (beyond merge_gap_m, 5 cm): a separate shape, nothing merged.
    far = box(2.6, 1.3, 2.8, 1.5)
    assert replanner._merge(far, robot) == (far, [], math.inf)


def test_shapes_are_not_merged_where_their_hull_would_cover_the_robot(tmp_path: Path) -> None:
    from shapely.geometry import box

    mission = load_mission(corridor(tmp_path, "create2"))
    replanner = Replanner(mission, replace(plan_file_of(plan_mission(mission), "corridor"), mission=mission))
    # Two thin shapes meeting at a corner, an L around the robot standing in its inside corner: their
    # hull would cover the robot's centre, which no box can do.
    replanner._add(box(2.2, 1.0, 2.25, 1.6), 0.04)
    robot = (2.0, 1.2, 0.0)
    assert replanner._merge(box(1.6, 1.55, 2.2, 1.6), robot)[1] == []
    assert replanner._merge(box(1.6, 1.55, 2.2, 1.6), (1.6, 0.8, 0.0))[1] == [0]
    replanner.config = ReplanConfig(merge_gap_m=0.0)  # off: never merged
    assert replanner._merge(box(1.6, 1.55, 2.2, 1.6), (1.6, 0.8, 0.0))[1] == []


#: A box the route meets at its corner, among three obstacles: a cut-out of tools/bench_replan.py's
#: room-1 (tools/bench_plan.random_mission(16, seed=1)) around its first box, from 1 m before it.
ROOM1_OBSTACLES = [
    [[2.5341, 0.9872], [2.6539, 1.2247], [2.5352, 1.3746], [2.2406, 1.2432], [2.3002, 1.0242]],
    [
        [1.0099, 1.3198],
        [1.034, 1.1023],
        [1.1978, 1.0339],
        [1.3617, 1.1497],
        [1.3066, 1.3803],
        [1.1603, 1.423],
    ],
    [
        [1.1575, 2.1567],
        [1.374, 2.2119],
        [1.4917, 2.4227],
        [1.3121, 2.7195],
        [1.1122, 2.7294],
        [0.9485, 2.6032],
        [0.9508, 2.2892],
    ],
]
ROOM1_BOX = (1.887, 1.819, 2.234, 2.166)
START, GOAL = (1.7829343256609724, 0.845093587447167), 2.5707248102211633


def room1_cut(tmp_path: Path) -> Path:
    mission = {
        "name": "room-1 cut",
        "robot": robot_dict("create2"),
        "world": {"boundary": [[0, 0], [3.6, 0], [3.6, 3.6], [0, 3.6]], "obstacles": ROOM1_OBSTACLES},
        "start": {"x": START[0], "y": START[1], "heading": 82},
        "goal": {"x": GOAL, "y": GOAL},
    }
    path = tmp_path / "room1-cut.yaml"
    path.write_text(yaml.safe_dump(mission))
    return path


@pytest.mark.slow
def test_a_box_seen_again_is_merged_into_one_shape_and_not_met_a_third_time(tmp_path: Path) -> None:
    from shapely.geometry import Polygon, box

    path = room1_cut(tmp_path)
    # Merging the shapes as seen: the size prior is off (with it the box is met once:
    # test_replan_prior.py), and the 0.1 m/s cap holds for every sighting, as when this start was chosen
    # (with the higher off-path cap the unmerged run meets the box twice here too).
    low = WarningConfig(off_path_cap=False)
    runs = {
        gap: drive(
            path,
            "create2",
            replan=True,
            boxes=(ROOM1_BOX,),
            warning=low,
            config=ReplanConfig(merge_gap_m=gap, prior_size_m=0.0),
        )
        for gap in (0.0, ReplanConfig().merge_gap_m)
    }
    counts = {}
    for gap, run in runs.items():
        assert run.result.exit_code == 0 and run.goal_error() < 0.05, run.result.message()
        assert run.contact_speeds() == [] and run.worst_known_braking_violation() <= 0.01
        events = [e for e in run.events if e.get("event") == "replan"]
        # Every stop was for this one box: each shape added overlaps it (the simulator's truth).
        assert all(Polygon(e["obstacles"][0]).intersects(box(*ROOM1_BOX)) for e in events)
        counts[gap] = len(events)
        # The light bumps stopped it each time (no contact), and each new plan was made and logged.
        assert all(
            e["seen"]["stop"] == "obstacle" and e["plan_time"] > 0 and len(e["samples"]) > 10 for e in events
        )
        if gap > 0.0:  # the second sighting touches the first (corner) shape: one hull in its place
            assert events[1]["merged"] == 1
            first, second = Polygon(events[0]["obstacles"][0]), Polygon(events[1]["obstacles"][0])
            assert (
                second.area > first.area and second.buffer(0.02).intersection(first).area > 0.9 * first.area
            )
    # Unmerged, the detour round the thin corner shape meets the box a third time; merged, it does not.
    # The counts depend on the exact start (the runs are deterministic but chaotic: over 9 starts within
    # 1 cm and 1 degree of this one, merged re-planned no more often than unmerged in all, less in 4).
    assert counts[0.0] == 3 and counts[ReplanConfig().merge_gap_m] == 2


def test_a_cone_inside_an_added_shape_is_explained_by_the_map(tmp_path: Path) -> None:
    mission = load_mission(corridor(tmp_path, "create2"))
    shape = [(1.5, 0.8), (2.3, 0.8), (2.3, 1.6), (1.5, 1.6)]
    known = KnownMap(mission, [shape])
    inside = [(1.7, 1.0), (1.85, 1.0), (1.85, 1.1)]  # 0.15 m from every edge of the shape
    beside = [(0.6, 1.0), (0.75, 1.0), (0.75, 1.1)]  # open floor: 0.6 m from walls and shape
    assert known.explains(inside, 0.04)
    assert not known.explains(beside, 0.04)
    assert not KnownMap(mission).explains(inside, 0.04)  # without the shape, nothing explains it


@pytest.mark.parametrize("whole_deg", [-6, -3, -1, 0, 2, 3, 6])
def test_a_new_start_heading_near_0_is_whole_degrees_that_convert_back_exactly(whole_deg: int) -> None:
    from create_vc.executive.replan import start_heading_rad
    from create_vc.mission import looks_like_radians

    heading = start_heading_rad(math.radians(whole_deg + 0.2))
    assert math.degrees(heading) == whole_deg and not looks_like_radians(math.degrees(heading))
    assert abs(heading - math.radians(whole_deg)) < 1e-15
    assert start_heading_rad(0.5) == 0.5  # beyond ±2π degrees: as it is
