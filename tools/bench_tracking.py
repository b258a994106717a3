"""Tracking benchmark on the imperfect simulator: closed loop against open loop, for every mission.

Each mission in missions/ (or the given files) is planned once, then driven on createsim:// by a Create 2
(its 28.5 mm/s speed steps on; the example missions' Create 1 plans do not depend on the model) with the
correction on ("closed") and off ("open": the reference curvature only), under three simulator setups:

- ``imperfect``: the issue's imperfections, honestly: the left motor runs 3 % fast (the encoders see it;
  the executive is told nothing), slip noise 0.005 per wheel per 15 ms tick, 15 ms command latency.
- ``visible``: the same without slip, i.e. only errors the encoders can see: here the ground truth itself
  must meet the goals.
- ``scale``: a 3 % larger left wheel (invisible to the encoders), driven with the odometry calibration
  ``--wheel-scale 1.03,1`` ("closed+cal") and without it ("closed"), to show what the calibration does.

Columns: "odometry" figures are the executive's own (lateral error from its pose estimate, final distance
of its estimate to the goal); "truth" figures are the simulator's ground truth (max distance of the true
path from the plan, true final distance to the goal). Slip is invisible to the encoders, so in the
``imperfect`` rows the truth cannot beat dead reckoning: the "slip 1σ" column is the model's expected
sideways drift for the mission (tests/test_executive_sim.py: slip_drift_sigma_m).

Goals (issue 6): with correction, max lateral error ≤ 3 cm and final position error ≤ 3 cm, at least 5×
better than open loop, under 1 ms of CPU per step (p99); and always the true braking constraint kept
within 1 cm ("brake": max over the true trace of d(true speed) − clearance(true pose)). They are judged on
the truth in the ``visible`` and ``scale`` rows, and in the odometry frame in the ``imperfect`` rows,
where the truth columns show the dead-reckoning drift of slip on top.

    .venv/bin/python tools/bench_tracking.py [MISSION.yaml ...] [--seed N] [--setups imperfect,visible,scale]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from test_executive_sim import IMPERFECT, SLIP, VISIBLE, slip_drift_sigma_m  # noqa: E402

from create_vc.executive import RunOptions, TrackingGains  # noqa: E402
from firmware_protocol import geometry  # noqa: E402
from tests.executive.test_executive_simruns import mission_paths, planned, run_on_sim  # noqa: E402

GOAL_M = 0.03
GOAL_RATIO = 5.0
GOAL_CPU_S = 1e-3
MODEL = "create2"
SCALE = "scale_left=1.03&latency=0.015"
SETUPS = {
    "imperfect": (IMPERFECT, (("closed", True, (1.0, 1.0)), ("open", False, (1.0, 1.0)))),
    "visible": (VISIBLE, (("closed", True, (1.0, 1.0)), ("open", False, (1.0, 1.0)))),
    "scale": (SCALE, (("closed+cal", True, (1.03, 1.0)), ("closed", True, (1.0, 1.0)))),
}


def _row(
    path: Path, setup: str, sim_opts: str, mode: str, correction: bool, cal: tuple[float, float], seed: int
):
    run = run_on_sim(
        path,
        sim_opts,
        calibrate=cal,
        options=RunOptions(gains=TrackingGains(enabled=correction)),
        seed=seed,
        model=MODEL,
    )
    r = run.result
    return {
        "ok": r.ok,
        "outcome": "goal" if r.ok else f"{r.stop_code} s={r.final_s_m:.1f}",
        "odo_lat": r.max_lateral_error_m,
        "odo_fin": r.final_position_error_m,
        "truth_lat": run.truth_path_error(),
        "truth_fin": run.truth_goal_error(),
        "brake": run.worst_braking_violation(),
        "time": r.travel_time_s,
        "plan": r.plan_time_s,
        "cpu_med": r.step_cpu_median_s,
        "cpu_p99": r.step_cpu_p99_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("missions", nargs="*", type=Path)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--setups", default="imperfect,visible,scale")
    args = parser.parse_args()
    setups = [s.strip() for s in args.setups.split(",") if s.strip()]
    unknown = [s for s in setups if s not in SETUPS]
    if unknown:
        parser.error(f"unknown setup(s) {unknown}; choose from {', '.join(SETUPS)}")
    paths = args.missions or mission_paths()
    print(f"model {MODEL} (speed steps on), seed {args.seed}")
    for name in setups:
        print(
            f"  {name:<10} {SETUPS[name][0]}"
            + ("  (odometry calibrated 1.03,1 in closed+cal)" if name == "scale" else "")
        )
    head = (
        f"{'mission':<22}{'setup':<10}{'mode':<11}{'result':<13}"
        f"{'odom lat':>9}{'odom fin':>10}{'truth lat':>10}{'truth fin':>10}{'slip 1σ':>8}{'brake':>8}"
        f"{'time':>7}{'plan':>7}{'cpu med':>9}{'cpu p99':>9}"
    )
    print(head)
    print("-" * len(head))
    verdicts: list[str] = []
    worst_p99 = 0.0
    for path in paths:
        mission, plan, ref = planned(str(path))
        sigma = slip_drift_sigma_m(ref.length_m, plan["mean_speed"], SLIP, geometry(MODEL).wheel_base_m)
        for name in setups:
            sim_opts, modes = SETUPS[name]
            rows = {}
            for mode, correction, cal in modes:
                row = rows[mode] = _row(path, name, sim_opts, mode, correction, cal, args.seed)
                worst_p99 = max(worst_p99, row["cpu_p99"])
                slip_col = f"{sigma * 100:6.1f}cm" if name == "imperfect" else f"{'-':>8}"
                print(
                    f"{path.stem[:21]:<22}{name:<10}{mode:<11}{row['outcome']:<13}"
                    f"{row['odo_lat'] * 100:7.2f}cm{row['odo_fin'] * 100:8.2f}cm"
                    f"{row['truth_lat'] * 100:8.2f}cm{row['truth_fin'] * 100:8.2f}cm{slip_col}"
                    f"{row['brake'] * 100:6.2f}cm{row['time']:6.1f}s{row['plan']:6.1f}s"
                    f"{row['cpu_med'] * 1e3:7.3f}ms{row['cpu_p99'] * 1e3:7.3f}ms"
                )
            verdicts.append(_verdict(path.stem, name, rows))
            print(f"{'':<22}{'':<10}{verdicts[-1]}")
    print()
    print("goals: max lateral ≤ 3 cm, final ≤ 3 cm, ≥ 5x better than open loop, CPU p99 < 1 ms per step")
    print(
        f"worst CPU p99 per step: {worst_p99 * 1e3:.3f} ms ({'met' if worst_p99 < GOAL_CPU_S else 'NOT met'})"
    )
    failed = [v for v in verdicts if "NOT met" in v]
    print(f"{len(verdicts) - len(failed)} of {len(verdicts)} mission/setup rows meet their goals")


def _verdict(mission: str, setup: str, rows: dict) -> str:
    """Which goals a mission/setup meets, judged where they can be met (see the module docstring)."""
    if setup == "scale":
        cal, raw = rows["closed+cal"], rows["closed"]
        ok = cal["ok"] and cal["truth_lat"] <= GOAL_M and cal["truth_fin"] <= GOAL_M and cal["brake"] <= 0.01
        return (
            f"truth max lateral/final: calibrated "
            f"{cal['truth_lat'] * 100:.2f}/{cal['truth_fin'] * 100:.2f} cm, "
            f"uncalibrated {raw['truth_lat'] * 100:.2f}/{raw['truth_fin'] * 100:.2f} cm; "
            f"goals {'met' if ok else 'NOT met'}"
        )
    closed, open_loop = rows["closed"], rows["open"]
    ratio_truth = open_loop["truth_lat"] / max(closed["truth_lat"], 1e-9)
    ratio_odo = open_loop["odo_lat"] / max(closed["odo_lat"], 1e-9)
    # With slip on, the truth carries drift no loop can see: the tracking goals and the ratio are judged in
    # the odometry frame (what the controller controls). With only visible errors, on the truth.
    if setup == "imperfect":
        lateral, final, ratio = closed["odo_lat"], closed["odo_fin"], ratio_odo
    else:
        lateral, final, ratio = closed["truth_lat"], closed["truth_fin"], ratio_truth
    ok = (
        closed["ok"]
        and lateral <= GOAL_M
        and final <= GOAL_M
        and ratio >= GOAL_RATIO
        and closed["brake"] <= 0.01
    )
    judged = "odometry" if setup == "imperfect" else "truth"
    return (
        f"open/closed max lateral: truth {ratio_truth:.1f}x, odometry {ratio_odo:.1f}x; "
        f"goals judged on {judged}: {'met' if ok else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
