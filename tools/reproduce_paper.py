"""Reproduce Manor & Rimon (2013)'s results against real baselines: compute -> results/paper.json -> render.

    .venv/bin/python tools/reproduce_paper.py                 # full run (reference at two resolutions)
    .venv/bin/python tools/reproduce_paper.py --quick         # coarse reference only, fewer δ values
    .venv/bin/python tools/reproduce_paper.py --render-only   # re-render paper.md and figures from paper.json
    nice -n 10 .venv/bin/python tools/reproduce_paper.py --vc-only   # only the vc costs against the stored
        # reference figures of OUT/paper.json (or --reference-times name=s,...): a table on stdout, minutes

What it computes (each table and figure in the note names its mission, parameters and this command):
Fig. 12/13 on the office scenario over δ; Table 1 (vc-method against DWA on the cluster and city
missions, with Figs. 14/15); Table 2 (the experiment's shortest, intermediate and vc trajectories, with
Fig. 17); both route costs against the near-optimal reference search on every mission, with its
resolution error; planning time against the reference's; and runs executed on the imperfect simulator
through `create-vc run --sim`. The reference searches run in worker processes while the rest runs.

The compute step writes every number (and the paths and speed profiles the figures draw) to
``OUT/paper.json`` (its schema: tools/paper_data.py); tools/paper_report.py renders ``OUT/paper.md`` and
the figures from that file alone.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from create_vc.errors import PlanningError  # noqa: E402
from create_vc.mission import Mission, load_mission, mission_from_dict  # noqa: E402
from tools.paper_data import (  # noqa: E402
    SCHEMA,
    dwa_record,
    finite,
    mission_record,
    reference_record,
    trajectory_record,
    vc_record,
    write_data,
)
from tools.paper_report import render_report  # noqa: E402

MISSIONS = ("paper_experiment", "office", "cluster_i", "cluster_ii", "city_blocks")
TABLE1 = ("cluster_i", "cluster_ii", "city_blocks")
EXPERIMENT = "paper_experiment"
PAPER_TABLE1 = {"cluster_i": "≈ ½", "cluster_ii": "≈ ½", "city_blocks": "≈ ½"}  # the paper: vc ≈ half of DWA
PAPER_TABLE2 = {"shortest": (45.0, 0.08), "intermediate": (32.0, 0.14), "vc-method": (26.0, 0.26)}
#: The issue's imperfect robot: a 3% left motor gain (the encoders see it), slip noise, 15 ms latency.
IMPERFECT_SIM = "gain_left=1.03&slip=0.005&latency=0.015"
#: A 3% left wheel-size error (the encoders cannot see it), with the same slip and latency.
WHEEL_SIZE_SIM = "scale_left=1.03&slip=0.005&latency=0.015"
CALIBRATION = "1.03,1.0"  # --wheel-scale: the odometry calibration that matches the wheel-size error
CMD = ".venv/bin/python tools/reproduce_paper.py"
#: DWA variants run on every mission: name → (head guide, normalisation of the terms). ``navfn-max`` is the
#: one the paper describes (issue 19): head along a grid path to the goal, each term divided by its
#: maximum over the admissible candidates, so its DWA went "between the obstacles through low-clearance
#: passages"; ``goal`` and ``navfn`` (min-max) are kept for comparison.
DWA_VARIANTS = {"goal": ("goal", "minmax"), "navfn": ("navfn", "minmax"), "navfn-max": ("navfn", "max")}
DWA_PAPER_VARIANT = "navfn-max"
_T0 = time.perf_counter()


def log(message: str) -> None:
    """Progress on stdout with the elapsed time."""
    print(f"[{time.perf_counter() - _T0:7.1f} s] {message}", flush=True)


def mission_path(name: str) -> Path:
    """A mission given by name (missions/NAME.yaml) or by the path of its YAML file."""
    path = Path(name)
    if path.suffix in (".yaml", ".yml"):
        return path if path.is_absolute() else Path.cwd() / path
    return ROOT / "missions" / f"{name}.yaml"


def mission_name(spec: str) -> str:
    """The key a mission is reported under: its name, or its file's stem."""
    return Path(spec).stem


# ------------------------------------------------------------------------------------ computations


@dataclass
class VcResult:
    """The vc-method's plans for one mission (exact, paper and speedgraph costs) and the shortest route."""

    exact: Any  # Plan
    paper: Any  # Plan
    plan_time_s: float  # median wall time of plan_mission(cost="exact")
    speedgraph: Any = None  # Plan (cost="speedgraph", issue 19)
    speedgraph_time_s: float = math.nan  # its median wall time


def safety_model(m: Mission) -> Any:
    """The one safety model of the reproduction, for the planner and the reference search alike: the
    paper's (reaction time only, perfect localization), as the paper and its DWA assume."""
    from create_vc.safety import SafetyModel

    return SafetyModel.paper(m.robot)


def _timed_plans(m: Mission, cost: str, repeats: int) -> tuple[Any, float]:
    from create_vc.planner import plan_mission

    times, plan = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        plan = plan_mission(m, cost, safety=safety_model(m))
        times.append(time.perf_counter() - t0)
    return plan, statistics.median(times)


def _cpu_timed(m: Mission, cost: str, repeats: int) -> tuple[Any, float]:
    """The plan and the least CPU time (s) of ``repeats`` plannings: the least is the one least
    disturbed by other processes on a shared machine (issue 19's timing rule)."""
    from create_vc.planner import plan_mission

    times, plan = [], None
    for _ in range(repeats):
        t0 = time.process_time()
        plan = plan_mission(m, cost, safety=safety_model(m))
        times.append(time.process_time() - t0)
    return plan, min(times)


def stored_reference_times(path: Path) -> dict[str, float]:
    """Each mission's reference travel time (s) in the paper.json at ``path``, at the finest resolution
    it holds (fine, else coarse); missions without a found reference are left out."""
    data = json.loads(path.read_text(encoding="utf-8"))
    out: dict[str, float] = {}
    for name, by_res in data.get("reference", {}).items():
        for res in ("fine", "coarse"):
            rec = by_res.get(res)
            if rec and rec.get("found"):
                out[name] = float(rec["travel_time_s"])
                break
    return out


def vc_costs_table(names: tuple[str, ...], reference: dict[str, float], repeats: int) -> str:
    """A Markdown table: each mission's travel time under the three vc costs, each cost's ratio to the
    reference time, and the planning CPU time of exact and speedgraph (least of ``repeats``)."""
    rows = [
        "| mission | exact (s) | paper (s) | speedgraph (s) | reference (s) | exact / ref | speedgraph / ref "
        "| exact CPU (ms) | speedgraph CPU (ms) | speedgraph / exact CPU | certified |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for spec in names:
        name = mission_name(spec)
        m = load_mission(mission_path(spec))
        exact, t_exact = _cpu_timed(m, "exact", repeats)
        fast, t_fast = _cpu_timed(m, "speedgraph", repeats)
        paper, _ = _cpu_timed(m, "paper", 1)
        ref = reference.get(name, math.nan)
        te, tf = exact.trajectory.travel_time_s, fast.trajectory.travel_time_s
        ok = exact.certificate.ok and fast.certificate.ok and paper.certificate.ok
        rows.append(
            f"| {name} | {te:.2f} | {paper.trajectory.travel_time_s:.2f} | {tf:.2f} | {ref:.2f} "
            f"| {te / ref:.3f} | {tf / ref:.3f} | {t_exact * 1e3:.0f} | {t_fast * 1e3:.0f} "
            f"| {t_fast / t_exact:.2f} | {'yes' if ok else 'NO'} |"
        )
        log(rows[-1])
    return "\n".join(rows)


def plan_vc(m: Mission, repeats: int = 3) -> VcResult:
    from create_vc.planner import plan_mission

    exact, t_exact = _timed_plans(m, "exact", repeats)
    fast, t_fast = _timed_plans(m, "speedgraph", repeats)
    paper = plan_mission(m, "paper", safety=safety_model(m))
    return VcResult(exact, paper, t_exact, fast, t_fast)


def safety_models(missions: dict[str, Mission], vcs: dict[str, VcResult]) -> dict[str, Any]:
    """Both safety models' planned times (cost ``exact``): the paper's (every figure here) and the robot's
    (create_vc.safety.SafetyModel.for_robot: command latency, Create 2 speed reserve, localization margin
    m(s); the default of `create-vc plan` and of the executed runs). Cheap: one plan per mission."""
    from create_vc.planner import plan_mission
    from create_vc.safety import SafetyModel

    rows: dict[str, Any] = {}
    for n, m in missions.items():
        robot = SafetyModel.for_robot(m.robot)
        row: dict[str, Any] = {
            "paper_model": SafetyModel.paper(m.robot).describe(),
            "robot_model": robot.describe(),
            "paper_time_s": vcs[n].exact.trajectory.travel_time_s,
        }
        try:
            row["robot_time_s"] = plan_mission(m, "exact", safety=robot).trajectory.travel_time_s
        except PlanningError as error:
            row["robot_error"] = " ".join(str(error).split())
        rows[n] = row
    return rows


def reference_job(name: str, resolution_name: str) -> Any:
    """Worker: the reference search on one mission file (runs in a separate process), under the same
    safety model as the planner (``safety_model``), so their ratio is like for like."""
    from tools.baselines.reference import COARSE, FINE, reference_search

    res = {"coarse": COARSE, "fine": FINE}[resolution_name]
    m = load_mission(mission_path(name))
    return reference_search(m, res, safety=safety_model(m))


def office_sweep(deltas: list[float]) -> list[dict[str, Any]]:
    """Fig. 13 data: t(vc)/t(l_min) for both costs over δ, and whether the route left the shortest one."""
    from create_vc.planner import plan_mission
    from create_vc.safety import SafetyModel
    from create_vc.scenarios import office_mission

    rows = []
    for d in deltas:
        m = mission_from_dict(office_mission(d), f"office_mission({d:g})")
        model = SafetyModel.paper(m.robot)  # Fig. 13 assumes perfect localization, as the paper does
        exact = plan_mission(m, "exact", safety=model)
        paper = plan_mission(m, "paper", safety=model)
        assert exact.shortest is not None and exact.shortest_route is not None
        t_lmin = exact.shortest.travel_time_s
        rows.append(
            {
                "delta": d,
                "t_exact": exact.trajectory.travel_time_s,
                "t_paper": paper.trajectory.travel_time_s,
                "t_lmin": t_lmin,
                "switched_exact": exact.route.edges != exact.shortest_route.edges,
                "switched_paper": paper.route.edges != exact.shortest_route.edges,
            }
        )
    return rows


def intermediate_route(m: Mission, vc: VcResult) -> tuple[Any, Any] | None:
    """The experiment's trajectory 2: the fastest candidate route that is a different way from both the
    vc route and the shortest route (Hausdorff distance > 0.3 m from each), realized by the same rules."""
    import shapely

    from create_vc.planner.trajectory import build_trajectory
    from create_vc.planner.vcgraph import plan_routes

    ws = vc.exact.workspace
    routes = plan_routes(ws, m.start, m.goal, k=20)
    vc_line = shapely.LineString(vc.exact.route.polyline)
    short_line = shapely.LineString(vc.exact.shortest_route.polyline)
    best = None
    for r in routes.candidates:
        line = shapely.LineString(r.polyline)
        if (
            min(shapely.hausdorff_distance(line, vc_line), shapely.hausdorff_distance(line, short_line))
            <= 0.3
        ):
            continue
        try:
            tr = build_trajectory(r.polyline, ws, m.robot, m.start.heading_rad, m.goal.heading_rad)
        except PlanningError:
            continue
        if best is None or tr.travel_time_s < best[1].travel_time_s:
            best = (r, tr)
    return best


def executed_run(name: str, sim_opts: str | None, extra: tuple[str, ...] = ()) -> dict[str, Any]:
    """`create-vc run MISSION --sim --quiet --log` on the simulator: the run log's summary line, plus the
    simulator's ground-truth final position error (``truth_error``) from the log's truth trace."""
    exe = ROOT / ".venv" / "bin" / "create-vc"
    program = [str(exe)] if exe.exists() else [sys.executable, "-m", "create_vc"]
    with tempfile.TemporaryDirectory() as tmp:
        log_path = Path(tmp) / "run.jsonl"
        cmd = [*program, "run", str(mission_path(name)), "--sim", "--quiet", "--log", str(log_path)]
        if sim_opts:
            cmd += ["--sim-opts", sim_opts]
        cmd += list(extra)
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=ROOT)
        except (OSError, subprocess.TimeoutExpired) as error:
            return {"error": f"could not run: {error}"}
        summary: dict[str, Any] = {}
        truth_end: list[float] | None = None
        if log_path.exists():
            for line in log_path.read_text(encoding="utf-8").splitlines():
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if rec.get("kind") == "summary":
                    summary = rec
                elif rec.get("kind") == "truth" and rec.get("trace"):
                    truth_end = rec["trace"][-1]
        if summary and truth_end is not None:
            m = load_mission(mission_path(name))
            summary["truth_error"] = math.hypot(truth_end[1] - m.goal.x_m, truth_end[2] - m.goal.y_m)
        summary["returncode"] = proc.returncode
        summary["stderr"] = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else ""
        return summary


# ------------------------------------------------------------------------------------------- compute


@dataclass(frozen=True)
class Options:
    """What to compute; the defaults are the full reproduction."""

    missions: tuple[str, ...] = MISSIONS  # names (missions/NAME.yaml) or YAML paths
    table1: tuple[str, ...] = TABLE1
    experiment: str | None = EXPERIMENT
    resolutions: tuple[str, ...] = ("coarse", "fine")
    deltas: tuple[float, ...] = tuple(round(float(x), 2) for x in np.arange(1.0, 5.001, 0.1))
    dwa_timeout_s: float | None = None  # None: DwaParams' default
    runs: bool = True
    jobs: int = 2
    quick: bool = False
    command: str = CMD
    scope: str = "full run"  # how the note describes what was run


def compute(opts: Options) -> dict[str, Any]:
    """Run every computation and return the paper.json data (see the module docstring for its schema)."""
    from tools.baselines.dwa import DwaParams, run_dwa
    from tools.baselines.reference import COARSE, FINE

    paths = {mission_name(spec): mission_path(spec) for spec in opts.missions}
    missions = {n: load_mission(p) for n, p in paths.items()}
    names = list(missions)

    # The reference searches are the long pole: start them first, largest worlds first.
    order = sorted(names, key=lambda n: -_area(missions[n]))
    pool = ProcessPoolExecutor(max_workers=max(1, opts.jobs))
    futures: dict[tuple[str, str], Future[Any]] = {}
    for res_name in reversed(opts.resolutions):
        for n in order:
            futures[(n, res_name)] = pool.submit(reference_job, str(paths[n]), res_name)
    log(f"submitted {len(futures)} reference searches to {opts.jobs} workers")

    vcs: dict[str, VcResult] = {}
    for n in names:
        vcs[n] = plan_vc(missions[n])
        log(
            f"vc-method {n}: exact {vcs[n].exact.trajectory.travel_time_s:.2f} s, "
            f"paper {vcs[n].paper.trajectory.travel_time_s:.2f} s, "
            f"speedgraph {vcs[n].speedgraph.trajectory.travel_time_s:.2f} s, planning "
            f"{vcs[n].plan_time_s * 1e3:.0f} ms (speedgraph {vcs[n].speedgraph_time_s * 1e3:.0f} ms)"
        )

    models = safety_models(missions, vcs)
    log("both safety models planned")

    sweep = office_sweep(list(opts.deltas)) if opts.deltas else []
    log(f"office sweep over {len(opts.deltas)} values of δ done")

    dwa_params: dict[str, Any] = {} if opts.dwa_timeout_s is None else {"timeout_s": opts.dwa_timeout_s}
    dwas: dict[str, dict[str, Any]] = {}
    for n in names:
        dwas[n] = {}
        for variant, (guide, normalise) in DWA_VARIANTS.items():
            res = run_dwa(missions[n], DwaParams(guide=guide, normalise=normalise, **dwa_params))
            dwas[n][variant] = dwa_record(res, vcs[n].exact.workspace)
            log(f"DWA-{variant} {n}: {res.outcome}, {res.travel_time_s:.2f} s, {res.length_m:.2f} m")

    experiment = None
    if opts.experiment is not None and mission_name(opts.experiment) in vcs:
        name = mission_name(opts.experiment)
        vc = vcs[name]
        trajs: list[dict[str, Any]] = []
        if vc.exact.shortest is not None:
            trajs.append({"label": "shortest", **trajectory_record(vc.exact.shortest)})
        inter = intermediate_route(missions[name], vc)
        if inter is not None:
            trajs.append({"label": "intermediate", **trajectory_record(inter[1])})
        trajs.append({"label": "vc-method", **trajectory_record(vc.exact.trajectory)})
        experiment = {"mission": name, "trajectories": trajs}
        log("experiment trajectories done")

    runs: dict[str, dict[str, Any]] = {}
    if opts.runs:
        for n in names:
            spec = str(paths[n])
            runs[n] = {
                "ideal": executed_run(spec, None),
                "imperfect": executed_run(spec, IMPERFECT_SIM),
                "uncalibrated": executed_run(spec, WHEEL_SIZE_SIM),
                "calibrated": executed_run(spec, WHEEL_SIZE_SIM, ("--wheel-scale", CALIBRATION)),
            }
            log(
                f"executed runs {n}: exit codes "
                + ", ".join(f"{k} {r.get('returncode')}" for k, r in runs[n].items())
            )

    reference: dict[str, dict[str, Any]] = {n: {} for n in names}
    for (n, res_name), fut in futures.items():
        try:
            ref = fut.result()
        except Exception as error:  # a failed search is reported, not fatal
            log(f"reference {n} {res_name} failed: {error}")
            reference[n][res_name] = None
            continue
        reference[n][res_name] = reference_record(ref)
        log(
            f"reference {n} {res_name}: {'found' if ref.found else 'NOT FOUND'} {ref.travel_time_s:.2f} s "
            f"({ref.expansions} expansions, {ref.planning_time_s:.0f} s)"
        )
    pool.shutdown()

    res_defs = {r.name: r for r in (COARSE, FINE)}
    data = {
        "schema": SCHEMA,
        "generated_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "command": opts.command,
        "quick": opts.quick,
        "scope": opts.scope,
        "resolutions": list(opts.resolutions),
        "resolution_defs": {
            k: {
                "step_m": v.step_m,
                "cell_m": v.cell_m,
                "headings": v.headings,
                "curvatures_per_side": v.curvatures_per_side,
                "sample_m": v.sample_m,
            }
            for k, v in res_defs.items()
        },
        "sim_options": {"imperfect": IMPERFECT_SIM, "wheel_size": WHEEL_SIZE_SIM, "calibration": CALIBRATION},
        "table1": [mission_name(n) for n in opts.table1 if mission_name(n) in missions],
        "paper_table1": PAPER_TABLE1,
        "paper_table2": {k: list(v) for k, v in PAPER_TABLE2.items()},
        "missions": {n: mission_record(m) for n, m in missions.items()},
        "vc": {
            n: vc_record(vc.exact, vc.paper, vc.plan_time_s, vc.speedgraph, vc.speedgraph_time_s)
            for n, vc in vcs.items()
        },
        "dwa_variants": {k: {"guide": g, "normalise": h} for k, (g, h) in DWA_VARIANTS.items()},
        "dwa_paper_variant": DWA_PAPER_VARIANT,
        "office_sweep": sweep,
        "dwa": dwas,
        "experiment": experiment,
        "reference": reference,
        "runs": runs,
        "safety_models": models,
    }
    return finite(data)


def _area(m: Mission) -> float:
    xs = [p[0] for p in m.world.boundary]
    ys = [p[1] for p in m.world.boundary]
    return (max(xs) - min(xs)) * (max(ys) - min(ys))


def _names(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in text.split(",") if s.strip())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="coarse reference only, fewer δ values")
    parser.add_argument("--out", default=str(ROOT / "results"), help="output folder (default results/)")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes for the reference searches")
    parser.add_argument("--no-runs", action="store_true", help="skip the executed simulator runs")
    parser.add_argument(
        "--render-only",
        action="store_true",
        help="compute nothing: render paper.md and figures from OUT/paper.json",
    )
    parser.add_argument("--missions", type=_names, default=None, help="comma-separated names or YAML paths")
    parser.add_argument(
        "--table1", type=_names, default=None, help="missions of Table 1 (default: the paper's)"
    )
    parser.add_argument(
        "--experiment", default=None, help="the mission of Table 2 (default paper_experiment)"
    )
    parser.add_argument("--resolutions", type=_names, default=None, help="reference resolutions: coarse,fine")
    parser.add_argument(
        "--deltas", default=None, help="office sweep δ values, comma-separated ('' skips the sweep)"
    )
    parser.add_argument("--dwa-timeout", type=float, default=None, help="simulated s before DWA gives up")
    parser.add_argument(
        "--vc-only",
        action="store_true",
        help="only plan the vc costs and print them against the stored reference (no reference search)",
    )
    parser.add_argument(
        "--reference-times",
        default=None,
        help="with --vc-only: reference travel times name=seconds,... (default: those in OUT/paper.json)",
    )
    parser.add_argument("--repeat", type=int, default=3, help="with --vc-only: plannings timed per cost")
    args = parser.parse_args(argv)
    out = Path(args.out)
    data_path = out / "paper.json"
    if args.vc_only:
        reference = stored_reference_times(data_path) if data_path.is_file() else {}
        try:
            for item in _names(args.reference_times or ""):
                name, _, value = item.partition("=")
                reference[name.strip()] = float(value)
        except ValueError:
            parser.error(
                f"--reference-times: {args.reference_times!r} is not name=seconds,...: e.g. cluster_ii=31.03"
            )
        if args.repeat < 1:
            parser.error(f"--repeat: {args.repeat} is not a count: give 1 or more")
        print(vc_costs_table(args.missions or MISSIONS, reference, args.repeat))
        return 0
    out.mkdir(parents=True, exist_ok=True)
    if args.render_only:
        from tools.paper_report import load_data

        if not data_path.is_file():
            parser.error(f"no {data_path} to render: run without --render-only first")
        log(f"wrote {render_report(load_data(data_path), out)}")
        return 0

    if args.resolutions is not None and not set(args.resolutions) <= {"coarse", "fine"}:
        parser.error(f"--resolutions takes coarse and/or fine, got {','.join(args.resolutions)}")
    defaults = Options()
    subset = any(
        getattr(args, k) is not None
        for k in ("missions", "table1", "experiment", "resolutions", "deltas", "dwa_timeout")
    )
    given = list(sys.argv[1:] if argv is None else argv)
    command = " ".join([CMD, *(shlex.quote(a) for a in given)])
    if subset:
        scope = "a subset, see the command"
    elif args.quick:
        scope = "quick: coarse reference only, δ step 0.5"
    else:
        scope = "full run"
    deltas = tuple(round(float(x), 2) for x in np.arange(1.0, 5.01, 0.5)) if args.quick else defaults.deltas
    if args.deltas is not None:
        deltas = tuple(float(x) for x in _names(args.deltas))
    opts = Options(
        missions=args.missions or defaults.missions,
        table1=args.table1 if args.table1 is not None else defaults.table1,
        experiment=args.experiment or defaults.experiment,
        resolutions=args.resolutions or (("coarse",) if args.quick else defaults.resolutions),
        deltas=deltas,
        dwa_timeout_s=args.dwa_timeout,
        runs=not args.no_runs,
        jobs=args.jobs,
        quick=args.quick,
        command=command,
        scope=scope,
    )
    import matplotlib

    matplotlib.use("Agg")
    data = compute(opts)
    write_data(data, data_path)
    log(f"wrote {data_path}")
    log(f"wrote {render_report(data, out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
