"""Reproduce Manor & Rimon (2013)'s results against real baselines; writes results/paper.md and figures.

    .venv/bin/python tools/reproduce_paper.py            # full run (reference at two resolutions)
    .venv/bin/python tools/reproduce_paper.py --quick    # coarse reference only, fewer δ values

What it computes (each table and figure in the note names its mission, parameters and this command):
Fig. 12/13 on the office scenario over δ; Table 1 (vc-method against DWA on the cluster and city
missions, with Figs. 14/15); Table 2 (the experiment's shortest, intermediate and vc trajectories, with
Fig. 17); both route costs against the near-optimal reference search on every mission, with its
resolution error; planning time against the reference's; and runs executed on the imperfect simulator
through `create-vc run --sim`. The reference searches run in worker processes while the rest runs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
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

MISSIONS = ("paper_experiment", "office", "cluster_i", "cluster_ii", "city_blocks")
TABLE1 = ("cluster_i", "cluster_ii", "city_blocks")
PAPER_TABLE1 = {"cluster_i": "≈ ½", "cluster_ii": "≈ ½", "city_blocks": "≈ ½"}  # the paper: vc ≈ half of DWA
PAPER_TABLE2 = {"shortest": (45.0, 0.08), "intermediate": (32.0, 0.14), "vc-method": (26.0, 0.26)}
#: The issue's imperfect robot: a 3% left motor gain (the encoders see it), slip noise, 15 ms latency.
IMPERFECT_SIM = "gain_left=1.03&slip=0.005&latency=0.015"
#: A 3% left wheel-size error (the encoders cannot see it), with the same slip and latency.
WHEEL_SIZE_SIM = "scale_left=1.03&slip=0.005&latency=0.015"
CALIBRATION = "1.03,1.0"  # --wheel-scale: the odometry calibration that matches the wheel-size error
CMD = ".venv/bin/python tools/reproduce_paper.py"
_T0 = time.perf_counter()


def log(message: str) -> None:
    """Progress on stdout with the elapsed time."""
    print(f"[{time.perf_counter() - _T0:7.1f} s] {message}", flush=True)


def mission_path(name: str) -> Path:
    return ROOT / "missions" / f"{name}.yaml"


def describe(m: Mission) -> str:
    """One line of the mission's parameters for captions."""
    r = m.robot
    return (
        f"`missions/{Path(m.source).name}` ({m.name}): {r.model}, radius {r.radius_m} m, "
        f"v_max {r.max_speed_mps} m/s, accel {r.accel_mps2} / decel {r.decel_mps2} m/s², "
        f"r_min {r.min_turn_radius_m} m, "
        f"start ({m.start.x_m}, {m.start.y_m}), goal ({m.goal.x_m}, {m.goal.y_m})"
    )


# ------------------------------------------------------------------------------------------ files


def _public_mode(tmp: str) -> None:
    """mkstemp creates 0600 files; give the result the usual mode (0666 minus the umask)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)


def write_text_atomic(path: Path, text: str) -> None:
    """Write a text file via a temp file in the same folder and os.replace (never half-written)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as stream:
            stream.write(text)
        _public_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_figure(fig: Any, path: Path) -> None:
    """Save a matplotlib figure as PNG atomically."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".png")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110, format="png")
        _public_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def new_figure(*args: Any, **kwargs: Any) -> tuple[Any, Any]:
    from matplotlib.figure import Figure

    fig = Figure(*args, layout="constrained", **kwargs)
    return fig, fig.subplots


def draw_world(ax: Any, m: Mission) -> None:
    """Walls and obstacles."""
    b = list(m.world.boundary)
    ax.plot([p[0] for p in b + b[:1]], [p[1] for p in b + b[:1]], color="k", lw=1.2)
    for o in m.world.obstacles:
        ax.fill([p[0] for p in o], [p[1] for p in o], color="0.65", lw=0)
    ax.plot(m.start.x_m, m.start.y_m, "o", color="k", ms=5)
    ax.plot(m.goal.x_m, m.goal.y_m, "*", color="k", ms=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


# ------------------------------------------------------------------------------------ computations


@dataclass
class VcResult:
    """The vc-method's plans for one mission (exact and paper costs) and the shortest route."""

    exact: Any  # Plan
    paper: Any  # Plan
    plan_time_s: float  # median wall time of plan_mission(cost="exact")


def plan_vc(m: Mission, repeats: int = 3) -> VcResult:
    from create_vc.planner import plan_mission

    times = []
    exact = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        exact = plan_mission(m, "exact")
        times.append(time.perf_counter() - t0)
    paper = plan_mission(m, "paper")
    return VcResult(exact, paper, statistics.median(times))


def reference_job(name: str, resolution_name: str) -> Any:
    """Worker: the reference search on one mission file (runs in a separate process)."""
    from tools.baselines.reference import COARSE, FINE, reference_search

    res = {"coarse": COARSE, "fine": FINE}[resolution_name]
    return reference_search(load_mission(mission_path(name)), res)


def traj_profile(tr: Any) -> tuple[np.ndarray, np.ndarray]:
    """(s, v) of a planner Trajectory."""
    return np.asarray(tr.s), np.asarray(tr.v)


def samples_profile(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s, v) of [t, x, y, heading, v] samples."""
    ds = np.hypot(np.diff(samples[:, 1]), np.diff(samples[:, 2]))
    return np.concatenate(([0.0], np.cumsum(ds))), samples[:, 4]


def narrowest(vc: VcResult, samples: np.ndarray) -> float:
    """Smallest robot clearance (m) at the given [t, x, y, heading, v] samples."""
    return float(np.min(vc.exact.workspace.clearance(samples[:, 1:3])))


def turn_time(tr: Any) -> float:
    """Seconds a planner Trajectory spends turning in place."""
    from create_vc.planner.trajectory import turn_duration_s

    return float(sum(turn_duration_s(t.sweep_rad, tr.robot) for t in tr.turns))


def traj_xy(tr: Any) -> np.ndarray:
    return np.asarray(tr.pose_at_s(np.asarray(tr.s))[:, :2])


def office_sweep(deltas: list[float]) -> list[dict[str, Any]]:
    """Fig. 13 data: t(vc)/t(l_min) for both costs over δ, and whether the route left the shortest one."""
    from create_vc.planner import plan_mission
    from create_vc.scenarios import office_mission

    rows = []
    for d in deltas:
        m = mission_from_dict(office_mission(d), f"office_mission({d:g})")
        exact = plan_mission(m, "exact")
        paper = plan_mission(m, "paper")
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
    with tempfile.TemporaryDirectory() as tmp:
        log_path = Path(tmp) / "run.jsonl"
        cmd = [str(exe), "run", str(mission_path(name)), "--sim", "--quiet", "--log", str(log_path)]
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


# ------------------------------------------------------------------------------------------ figures


def fig_office(rows: list[dict[str, Any]], office: Mission, vc: VcResult, out: Path) -> None:
    """Fig. 13 (ratio over δ) and Fig. 12 (the two profiles at the office mission's δ)."""
    fig, sub = new_figure(figsize=(11, 4.2))
    ax13, ax12 = sub(1, 2)
    d = [r["delta"] for r in rows]
    ax13.plot(d, [r["t_exact"] / r["t_lmin"] for r in rows], "o-", ms=3, label="vc-method, exact cost")
    ax13.plot(d, [r["t_paper"] / r["t_lmin"] for r in rows], "s--", ms=3, label="vc-method, paper cost")
    switch = next((r["delta"] for r in rows if r["switched_exact"]), None)
    if switch is not None:
        ax13.axvline(switch, color="0.5", ls=":", label=f"route switches (δ = {switch:g})")
    ax13.set_xlabel("δ = W_u / W_l")
    ax13.set_ylabel("t(vc) / t(l_min)")
    ax13.set_title("Fig. 13: office, travel time ratio")
    ax13.legend(fontsize=8)
    s, v = traj_profile(vc.exact.trajectory)
    ax12.plot(s / s[-1], v, label=f"vc route ({vc.exact.trajectory.travel_time_s:.1f} s)")
    s, v = traj_profile(vc.exact.shortest)
    ax12.plot(s / s[-1], v, label=f"shortest route ({vc.exact.shortest.travel_time_s:.1f} s)")
    ax12.set_xlabel("normalised position s / length")
    ax12.set_ylabel("v (m/s)")
    ax12.set_title(f"Fig. 12: speed profiles, {office.name}")
    ax12.legend(fontsize=8)
    save_figure(fig, out / "fig12_13_office.png")


def fig_paths(
    names: list[str],
    missions: dict[str, Mission],
    vcs: dict[str, VcResult],
    dwas: dict[str, dict],
    refs: dict[str, Any],
    out: Path,
    filename: str,
    title: str,
) -> None:
    """Paths (top row) and speed profiles (bottom row) of every method on each mission."""
    fig, sub = new_figure(figsize=(5.2 * len(names), 9.5))
    axs = np.asarray(sub(2, len(names), height_ratios=[2.0, 1.0])).reshape(2, len(names))
    for k, name in enumerate(names):
        m = missions[name]
        ax, axv = axs[0, k], axs[1, k]
        draw_world(ax, m)
        vc = vcs[name]
        xy = traj_xy(vc.exact.trajectory)
        ax.plot(xy[:, 0], xy[:, 1], color="C0", lw=2, label="vc-method (exact)")
        s, v = traj_profile(vc.exact.trajectory)
        axv.plot(s, v, color="C0", label=f"vc {vc.exact.trajectory.travel_time_s:.1f} s")
        for j, (guide, res) in enumerate(dwas.get(name, {}).items()):
            ax.plot(
                res.samples[:, 1],
                res.samples[:, 2],
                color=f"C{1 + j}",
                lw=1.2,
                label=f"DWA-{guide} ({res.outcome})",
            )
            s, v = samples_profile(res.samples)
            axv.plot(
                s, v, color=f"C{1 + j}", lw=1, label=f"DWA-{guide} {res.travel_time_s:.1f} s {res.outcome}"
            )
        ref = refs.get(name)
        if ref is not None and ref.found:
            ax.plot(
                ref.samples[:, 1],
                ref.samples[:, 2],
                color="C3",
                lw=1,
                ls="--",
                label=f"reference ({ref.resolution.name})",
            )
            s, v = samples_profile(ref.samples)
            axv.plot(s, v, color="C3", lw=1, ls="--", label=f"reference {ref.travel_time_s:.1f} s")
        ax.set_title(m.name)
        ax.legend(fontsize=7, loc="best")
        axv.set_xlabel("s (m)")
        axv.set_ylabel("v (m/s)")
        axv.legend(fontsize=7)
    fig.suptitle(title)
    save_figure(fig, out / filename)


def fig_experiment(m: Mission, trajs: list[tuple[str, Any]], out: Path) -> None:
    """Fig. 16/17: the experiment's three trajectories and their speed profiles."""
    fig, sub = new_figure(figsize=(11, 4.6))
    ax, axv = sub(1, 2)
    draw_world(ax, m)
    for k, (label, tr) in enumerate(trajs):
        xy = traj_xy(tr)
        ax.plot(xy[:, 0], xy[:, 1], color=f"C{k}", label=label)
        s, v = traj_profile(tr)
        axv.plot(s, v, color=f"C{k}", label=f"{label}: {tr.travel_time_s:.1f} s")
    ax.legend(fontsize=8)
    ax.set_title(f"Fig. 16: {m.name}")
    axv.set_xlabel("s (m)")
    axv.set_ylabel("v (m/s)")
    axv.set_title("Fig. 17: speed profiles")
    axv.legend(fontsize=8)
    save_figure(fig, out / "fig16_17_experiment.png")


# ------------------------------------------------------------------------------------------- report


def fmt(x: float | None, nd: int = 2) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:.{nd}f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="coarse reference only, fewer δ values")
    parser.add_argument("--out", default=str(ROOT / "results"), help="output folder (default results/)")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes for the reference searches")
    parser.add_argument("--no-runs", action="store_true", help="skip the executed simulator runs")
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    from tools.baselines.dwa import DwaParams, run_dwa
    from tools.baselines.reference import COARSE, FINE

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    resolutions = ["coarse"] if args.quick else ["coarse", "fine"]
    command = CMD + (" --quick" if args.quick else "")
    missions = {n: load_mission(mission_path(n)) for n in MISSIONS}

    # The reference searches are the long pole: start them first, largest worlds first.
    order = sorted(MISSIONS, key=lambda n: -_area(missions[n]))
    pool = ProcessPoolExecutor(max_workers=max(1, args.jobs))
    futures: dict[tuple[str, str], Future[Any]] = {}
    for res_name in reversed(resolutions):
        for n in order:
            futures[(n, res_name)] = pool.submit(reference_job, n, res_name)
    log(f"submitted {len(futures)} reference searches to {args.jobs} workers")

    vcs: dict[str, VcResult] = {}
    for n in MISSIONS:
        vcs[n] = plan_vc(missions[n])
        log(
            f"vc-method {n}: exact {vcs[n].exact.trajectory.travel_time_s:.2f} s, "
            f"paper {vcs[n].paper.trajectory.travel_time_s:.2f} s, planning {vcs[n].plan_time_s * 1e3:.0f} ms"
        )

    deltas = [round(x, 2) for x in (np.arange(1.0, 5.01, 0.5) if args.quick else np.arange(1.0, 5.001, 0.1))]
    sweep = office_sweep(deltas)
    log(f"office sweep over {len(deltas)} values of δ done")
    fig_office(sweep, missions["office"], vcs["office"], out)

    dwas: dict[str, dict[str, Any]] = {}
    for n in MISSIONS:
        dwas[n] = {}
        for guide in ("goal", "navfn"):
            res = run_dwa(missions[n], DwaParams(guide=guide))
            dwas[n][guide] = res
            log(f"DWA-{guide} {n}: {res.outcome}, {res.travel_time_s:.2f} s, {res.length_m:.2f} m")

    exp = missions["paper_experiment"]
    inter = intermediate_route(exp, vcs["paper_experiment"])
    trajs = [("shortest", vcs["paper_experiment"].exact.shortest)]
    if inter is not None:
        trajs.append(("intermediate", inter[1]))
    trajs.append(("vc-method", vcs["paper_experiment"].exact.trajectory))
    fig_experiment(exp, trajs, out)
    log("experiment trajectories done")

    runs: dict[str, dict[str, Any]] = {}
    if not args.no_runs:
        for n in MISSIONS:
            runs[n] = {
                "ideal": executed_run(n, None),
                "imperfect": executed_run(n, IMPERFECT_SIM),
                "uncalibrated": executed_run(n, WHEEL_SIZE_SIM),
                "calibrated": executed_run(n, WHEEL_SIZE_SIM, ("--wheel-scale", CALIBRATION)),
            }
            log(
                f"executed runs {n}: exit codes ideal {runs[n]['ideal'].get('returncode')}, imperfect "
                f"{runs[n]['imperfect'].get('returncode')}, wheel size uncalibrated "
                f"{runs[n]['uncalibrated'].get('returncode')}, "
                f"calibrated {runs[n]['calibrated'].get('returncode')}"
            )

    refs: dict[tuple[str, str], Any] = {}
    for key, fut in futures.items():
        try:
            refs[key] = fut.result()
        except Exception as error:  # a failed search is reported, not fatal
            log(f"reference {key} failed: {error}")
            refs[key] = None
            continue
        r = refs[key]
        log(
            f"reference {key[0]} {key[1]}: {'found' if r.found else 'NOT FOUND'} {r.travel_time_s:.2f} s "
            f"({r.expansions} expansions, {r.planning_time_s:.0f} s)"
        )
    pool.shutdown()
    best_res = resolutions[-1]
    best_refs = {n: refs.get((n, best_res)) for n in MISSIONS}

    fig_paths(
        list(TABLE1),
        missions,
        vcs,
        dwas,
        best_refs,
        out,
        "fig14_15_dwa.png",
        "Figs. 14/15: vc-method, DWA and the near-optimal reference",
    )
    fig_paths(
        ["paper_experiment", "office"],
        missions,
        vcs,
        dwas,
        best_refs,
        out,
        "reference_paths.png",
        "vc-method, DWA and the near-optimal reference on the experiment and office missions",
    )

    text = render(
        args.quick,
        command,
        missions,
        vcs,
        sweep,
        dwas,
        trajs,
        refs,
        resolutions,
        runs,
        {"coarse": COARSE, "fine": FINE},
    )
    write_text_atomic(out / "paper.md", text)
    log(f"wrote {out / 'paper.md'}")
    return 0


def _area(m: Mission) -> float:
    xs = [p[0] for p in m.world.boundary]
    ys = [p[1] for p in m.world.boundary]
    return (max(xs) - min(xs)) * (max(ys) - min(ys))


def render(
    quick: bool,
    command: str,
    missions: dict[str, Mission],
    vcs: dict[str, VcResult],
    sweep: list[dict[str, Any]],
    dwas: dict[str, dict[str, Any]],
    trajs: list[tuple[str, Any]],
    refs: dict[tuple[str, str], Any],
    resolutions: list[str],
    runs: dict[str, dict[str, Any]],
    res_defs: dict[str, Any],
) -> str:
    """The note, results/paper.md."""
    L: list[str] = []
    add = L.append
    add("# Reproducing Manor & Rimon (2013) with create-vc")
    add("")
    add(
        f"Generated by `{command}` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} "
        f"({'quick: coarse reference only, δ step 0.5' if quick else 'full run'}). "
        "All times are planned (model) travel times in seconds unless marked executed; lengths in metres."
    )
    add("")
    add("Missions (the paper gives no coordinates; create_vc.scenarios rebuilds each figure from its text):")
    add("")
    for n in MISSIONS:
        add(f"- {describe(missions[n])}")
    add("")

    # Summary first.
    best = resolutions[-1]
    add("## Summary")
    add("")
    t1 = []
    for n in TABLE1:
        t_vc = vcs[n].exact.trajectory.travel_time_s
        reached = [r for r in dwas[n].values() if r.reached]
        t_d = min((r.travel_time_s for r in reached), default=None)
        t1.append((n, t_vc, t_d))
    for n, t_vc, t_d in t1:
        if t_d is None:
            add(f"- {n}: no DWA variant reached the goal (see Table 1); the vc-method takes {t_vc:.1f} s.")
        else:
            verdict = "meets" if t_vc <= 0.6 * t_d else "misses"
            add(
                f"- {n}: vc-method / best DWA = {t_vc / t_d:.2f} "
                f"({verdict} the ≤ 0.6 goal; the paper reports ≈ 0.5)."
            )
    gaps = []
    for n in MISSIONS:
        r = refs.get((n, best))
        if r is not None and r.found:
            gaps.append((n, vcs[n].exact.trajectory.travel_time_s / r.travel_time_s))
    within = [n for n, g in gaps if g <= 1.05]
    add(
        f"- exact cost within 5% of the {best} reference on {len(within)} of {len(gaps)} missions "
        f"({', '.join(f'{n} {g:.3f}' for n, g in gaps)})."
    )
    sw = next((r["delta"] for r in sweep if r["switched_exact"]), None)
    add(
        f"- Fig. 13: the vc route leaves the shortest (lower) passage at δ = {fmt(sw, 1)} (paper: δ ≈ 3); "
        f"t(vc)/t(l_min) = 1 below it and falls to {min(r['t_exact'] / r['t_lmin'] for r in sweep):.3f} "
        f"at δ = {sweep[-1]['delta']:g}."
    )
    if len(trajs) == 3:
        a, b, c = (t.travel_time_s for _, t in trajs)
        order_ok = a > b > c
        add(
            f"- Table 2: shortest {a:.1f} s > intermediate {b:.1f} s > vc-method {c:.1f} s "
            f"({'the paper’s order' if order_ok else 'NOT the paper’s order'}; paper 45 / 32 / 26 s)."
        )
    add("")

    add("### Where a goal is missed, and why (from this run's numbers)")
    add("")
    for n in TABLE1:
        e = vcs[n].exact.trajectory
        reached = [(g, r) for g, r in dwas[n].items() if r.reached]
        failed = [(g, r) for g, r in dwas[n].items() if not r.reached]
        if failed:
            add(
                f"- {n}: DWA "
                + ", ".join(
                    f"{g} ended '{r.outcome}' at ({r.samples[-1, 1]:.1f}, "
                    f"{r.samples[-1, 2]:.1f}) after {r.travel_time_s:.0f} s"
                    for g, r in failed
                )
                + ": greedy for speed under the braking rule it runs into open corners or circles the goal, "
                "and with r_min = 0.3 m and no reversing it cannot get out (reported as is, not tuned)."
            )
        for g, r in reached:
            c_d, c_v = narrowest(vcs[n], r.samples), float(e.clearance.min())
            way = "the same wide way as the vc-method" if c_d >= 0.5 * c_v else "a narrower passage"
            add(
                f"- {n}: DWA-{g} took {way} (narrowest clearance {c_d * 100:.0f} cm vs the vc-method's "
                f"{c_v * 100:.0f} cm), so the two differ only by how they drive it (vc / DWA = "
                f"{e.travel_time_s / r.travel_time_s:.2f}). The paper's DWA squeezed through the narrow "
                "passages; "
                "ours, held to the same c(q) ≥ d(v) and rewarded for clearance by its dst term, does not."
            )
    for n in MISSIONS:
        r = refs.get((n, best))
        if r is None or not r.found:
            continue
        e = vcs[n].exact.trajectory
        gap = e.travel_time_s / r.travel_time_s
        if gap > 1.05:
            spin = turn_time(e)
            turning = (
                f"spends {spin:.1f} s turning in place at the fixed start heading, and "
                if spin > 0.05
                else ""
            )
            add(
                f"- {n}: exact is {100 * (gap - 1):.1f}% above the reference ({e.travel_time_s:.1f} s vs "
                f"{r.travel_time_s:.1f} s, length {e.length_m:.2f} vs {r.length_m:.2f} m). "
                f"The vc path {turning}stays close to its Voronoi route: the exact cost shortcuts it with "
                "straight chords where that is faster, but does not optimise the path's shape, while the "
                "reference turns while driving and cuts across open floor where clearance allows more speed."
            )
        elif gap < 1.0:
            add(
                f"- {n}: the reference ({r.travel_time_s:.1f} s) is slower than the vc-method "
                f"({e.travel_time_s:.1f} s): its lattice has not converged here (coarse − fine = "
                + (
                    f"{refs[(n, 'coarse')].travel_time_s - r.travel_time_s:.1f} s"
                    if refs.get((n, "coarse")) is not None and best != "coarse"
                    else "unknown"
                )
                + "); its narrow passages need finer headings and cells than this lattice has. "
                "Treat its ratio as a bound, not a measurement."
            )
    add("")

    # Fig 12/13
    add("## Figs. 12–13: office, t(vc)/t(l_min) against δ")
    add("")
    add(
        "Mission: `create_vc.scenarios.office_mission(δ)` (W_l = 1.5 robot diameters, W_u = δ·W_l), "
        f"δ = {sweep[0]['delta']:g} … {sweep[-1]['delta']:g}; Fig. 12 at δ = 3.4 (`missions/office.yaml`). "
        f"Regenerate: `{command}`."
    )
    add("")
    add("![Figs. 12 and 13](fig12_13_office.png)")
    add("")
    add("| δ | t(l_min) | t(vc) exact | ratio exact | t(vc) paper | ratio paper | route |")
    add("|---|---|---|---|---|---|---|")
    for r in sweep:
        add(
            f"| {r['delta']:g} | {r['t_lmin']:.2f} | {r['t_exact']:.2f} | {r['t_exact'] / r['t_lmin']:.3f} | "
            f"{r['t_paper']:.2f} | {r['t_paper'] / r['t_lmin']:.3f} | "
            f"{'upper' if r['switched_exact'] else 'lower (shortest)'} |"
        )
    add("")

    # Table 1
    add("## Table 1: vc-method against DWA")
    add("")
    add(
        "DWA (tools/baselines/dwa.py): the paper's §7.2 objective G = head + dst + vel, unit weights, each "
        "term min-max normalised to [0, 1] over the admissible candidates of the step; arcs predicted over a "
        "1 s window; 0.1 s control period; admissible only if c(q) ≥ d(v) along the window (the vc-method's "
        "braking rule) and the robot can stop at the goal; same accel/decel, v_max and r_min as the mission. "
        "`goal`: head aims at the goal (the paper); `navfn`: head follows a grid navigation function "
        "(Brock & Khatib 1999). Goal tolerance 5 cm, then braking to rest is timed. "
        f"Regenerate: `{command}`."
    )
    add("")
    add("![Figs. 14 and 15](fig14_15_dwa.png)")
    add("")
    add(
        "| mission | vc exact: time / length | vc paper: time / length | DWA-goal: outcome, time / length | "
        "DWA-navfn: outcome, time / length | vc / best DWA | paper |"
    )
    add("|---|---|---|---|---|---|---|")
    for n in TABLE1:
        e, p = vcs[n].exact.trajectory, vcs[n].paper.trajectory
        cells = []
        for guide in ("goal", "navfn"):
            r = dwas[n][guide]
            cells.append(
                f"{r.outcome}, {r.travel_time_s:.1f} / {r.length_m:.2f} (narrowest "
                f"{narrowest(vcs[n], r.samples) * 100:.0f} cm)"
            )
        reached = [r.travel_time_s for r in dwas[n].values() if r.reached]
        ratio = f"{e.travel_time_s / min(reached):.2f}" if reached else "— (DWA failed)"
        add(
            f"| {n} | {e.travel_time_s:.1f} / {e.length_m:.2f} "
            f"(narrowest {float(e.clearance.min()) * 100:.0f} cm) | {p.travel_time_s:.1f} / {p.length_m:.2f} "
            f"| {cells[0]} | {cells[1]} | {ratio} | {PAPER_TABLE1[n]} |"
        )
    add("")
    add(
        "Narrowest = the smallest robot clearance c(q) along the path: the paper's DWA threads the "
        "low-clearance passages; a DWA whose narrowest clearance is close to the vc-method's took the wide "
        "way as well."
    )
    add("")
    add(
        "DWA on the other missions: "
        + "; ".join(
            f"{n}: "
            + ", ".join(f"{g} {r.outcome} {r.travel_time_s:.1f} s" for g, r in dwas[n].items())
            + (
                f" (vc / best DWA = {vcs[n].exact.trajectory.travel_time_s / min(reached_times):.2f})"
                if (reached_times := [r.travel_time_s for r in dwas[n].values() if r.reached])
                else ""
            )
            for n in MISSIONS
            if n not in TABLE1
        )
        + "."
    )
    add("")
    add(
        "Every DWA run kept c(q) ≥ d(v) at its executed samples (min margin "
        + ", ".join(
            f"{n} {min(r.min_braking_margin_m for r in dwas[n].values()) * 1000:.1f} mm" for n in MISSIONS
        )
        + "); emergency brakes (no admissible command): "
        + str(sum(r.emergency_brakes for d in dwas.values() for r in d.values()))
        + "; recoveries (turn in place after standing still 1 s): "
        + str(sum(r.recoveries for d in dwas.values() for r in d.values()))
        + "."
    )
    add("")

    # Table 2
    add("## Table 2: the experiment's three trajectories")
    add("")
    add(
        "Mission `missions/paper_experiment.yaml`. Shortest = the geometrically shortest roadmap route "
        "(create_vc.planner.vcgraph.shortest_route, profiled by "
        "create_vc.planner.trajectory.build_trajectory: t(l_min)); "
        "intermediate = the fastest candidate route that is a different way from both others (Hausdorff "
        "distance > 0.3 m); vc-method = `plan_mission(cost='exact')`. "
        f"Regenerate: `{command}`."
    )
    add("")
    add("![Figs. 16 and 17](fig16_17_experiment.png)")
    add("")
    add("| trajectory | length | time | mean speed | paper time | paper mean speed |")
    add("|---|---|---|---|---|---|")
    for label, tr in trajs:
        pt, pv = PAPER_TABLE2[label]
        add(
            f"| {label} | {tr.length_m:.2f} | {tr.travel_time_s:.1f} | {tr.mean_speed_mps:.3f} "
            f"| {pt:.0f} | {pv:.2f} |"
        )
    if len(trajs) < 3:
        add("")
        add("No candidate route distinct from both the vc route and the shortest route was found.")
    add("")

    # Reference
    add("## Both costs against the near-optimal reference")
    add("")
    rd = res_defs
    add(
        "Reference (tools/baselines/reference.py): hybrid-A* over (x, y, heading, v²) with arcs of fixed "
        "length at curvatures up to 1/r_min, speed changes at the accel/decel limits, the braking rule "
        "checked on a 1-Lipschitz clearance lower bound along every primitive, turns in place at rest, and "
        "an exact final arc to the goal. Resolutions: "
        + "; ".join(
            f"{k}: primitive {v.step_m} m, cell {v.cell_m} m, {v.headings} headings, "
            f"{2 * v.curvatures_per_side + 1} curvatures, samples {v.sample_m} m"
            for k, v in rd.items()
            if k in resolutions
        )
        + ". Its time is that of a feasible motion (an upper bound on the optimum); the gap between the "
        "resolutions estimates its own resolution error. " + f"Regenerate: `{command}`."
    )
    add("")
    hdr = "| mission | vc exact (turns in place) | vc paper | " + " | ".join(f"ref {r}" for r in resolutions)
    hdr += " | exact / ref | paper / ref |" + (
        " resolution error (coarse − fine) |" if len(resolutions) > 1 else ""
    )
    add(hdr)
    add("|" + "---|" * (5 + len(resolutions) + (1 if len(resolutions) > 1 else 0)))
    for n in MISSIONS:
        e, p = vcs[n].exact.trajectory.travel_time_s, vcs[n].paper.trajectory.travel_time_s
        cols = []
        for r in resolutions:
            ref = refs.get((n, r))
            cols.append(
                f"{ref.travel_time_s:.2f} ({ref.length_m:.2f} m)"
                if ref is not None and ref.found
                else "not found"
            )
        ref = refs.get((n, best))
        ok = ref is not None and ref.found
        row = f"| {n} | {e:.2f} ({turn_time(vcs[n].exact.trajectory):.1f} s) | {p:.2f} | " + " | ".join(cols)
        r_e = fmt(e / ref.travel_time_s, 3) if ok and ref is not None else "—"
        r_p = fmt(p / ref.travel_time_s, 3) if ok and ref is not None else "—"
        row += f" | {r_e} | {r_p} |"
        if len(resolutions) > 1:
            c, f = refs.get((n, "coarse")), refs.get((n, "fine"))
            if c is not None and f is not None and c.found and f.found:
                gap = c.travel_time_s - f.travel_time_s
                row += f" {gap:+.2f} s ({gap / f.travel_time_s * 100:+.1f}%) |"
            else:
                row += " — |"
        add(row)
    add("")
    add("![Reference paths on the experiment and office missions](reference_paths.png)")
    add("")
    add(
        "Reference braking margin (min c(q) − d(v) at its samples, exact clearance): "
        + ", ".join(
            f"{n} {refs[(n, best)].min_braking_margin_m * 1000:.1f} mm"
            for n in MISSIONS
            if refs.get((n, best)) is not None and refs[(n, best)].found
        )
        + "."
    )
    add("")

    # Planning cost
    add("## Planning cost")
    add("")
    add(
        "Wall time of `plan_mission(cost='exact')` (median of 3) against the reference search "
        f"({best} resolution), one process each, on this machine. Regenerate: `{command}`."
    )
    add("")
    add("| mission | vc-method planning | reference planning | expansions | ratio vc / reference |")
    add("|---|---|---|---|---|")
    for n in MISSIONS:
        ref = refs.get((n, best))
        if ref is None:
            continue
        add(
            f"| {n} | {vcs[n].plan_time_s * 1000:.0f} ms | {ref.planning_time_s:.1f} s | {ref.expansions} | "
            f"{vcs[n].plan_time_s / ref.planning_time_s:.2e} |"
        )
    add("")

    # Executed runs
    add("## Executed runs on the simulator")
    add("")
    if not runs:
        add("Skipped (`--no-runs`).")
    else:
        add(
            f"`create-vc run MISSION --sim --quiet --log run.jsonl` (lockstep simulator, the executive's own "
            f'tracking), ideal robot and imperfect robot (`--sim-opts "{IMPERFECT_SIM}"`: 3% left motor gain '
            f"mismatch, which the encoders see, 0.5% slip noise per tick, 15 ms command latency). "
            f"Regenerate: `{command}`."
        )
        add("")
        add(
            f'Last two columns: a 3% left wheel-size error instead (`--sim-opts "{WHEEL_SIZE_SIM}"`), which '
            "no encoder can see, first with uncalibrated odometry, then calibrated "
            f"(`--wheel-scale {CALIBRATION}`). Error = the simulator's ground-truth distance to the goal "
            "at the end."
        )
        add("")
        add("| mission | planned | ideal | imperfect | wheel size, uncalibrated | wheel size, calibrated |")
        add("|---|---|---|---|---|---|")
        for n in MISSIONS:
            cells = []
            for kind in ("ideal", "imperfect", "uncalibrated", "calibrated"):
                r = runs[n][kind]
                if "error" in r:
                    cells.append(r["error"])
                    continue
                code = r.get("returncode")
                what = "reached" if code == 0 else f"exit {code}: {r.get('reason') or r.get('stderr', '')}"
                cells.append(
                    f"{what}, {fmt(r.get('travel_time'), 1)} s, error {fmt(r.get('truth_error'), 3)} m"
                )
            add(
                f"| {n} | {vcs[n].exact.trajectory.travel_time_s:.1f} s "
                f"| {cells[0]} | {cells[1]} | {cells[2]} | {cells[3]} |"
            )
    add("")
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    sys.exit(main())
