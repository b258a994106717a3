"""Tracking benchmark on the imperfect simulator: closed loop against open loop, for every mission.

For each mission in missions/ (or the given files) it plans once, then drives the plan on createsim://
with a 3 % left-wheel gain error (odometry calibrated for it), slip noise, 15 ms command latency and,
on Create 2, the 28.5 mm/s speed steps, twice: with the tracking correction and without (open loop:
the reference curvature only). It prints, per run, the max and final tracking error as the executive
measures them (odometry) and as the simulator knows them (ground truth: distance from the planned path,
distance to the goal), the travel time against the plan, and the loop's compute time per step.

Goals (issue 6): with correction, max lateral error ≤ 3 cm and final position error ≤ 3 cm, at least 5×
better than open loop, under 1 ms per step.

    .venv/bin/python tools/bench_tracking.py [MISSION.yaml ...] [--sim-opts "..."] [--uncalibrated]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from test_executive_simruns import mission_paths, planned, run_on_sim  # noqa: E402

from create_vc.executive import RunOptions, TrackingGains  # noqa: E402
from create_vc.executive.report import polyline_distance  # noqa: E402

IMPERFECT = "gain_left=1.03&slip=0.002&latency=0.015"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("missions", nargs="*", type=Path)
    parser.add_argument("--sim-opts", default=IMPERFECT)
    parser.add_argument("--uncalibrated", action="store_true", help="odometry not told about the 3 % gain")
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    paths = args.missions or mission_paths()
    calibrate = (1.0, 1.0) if args.uncalibrated else (1.03, 1.0)
    print(f"simulator: {args.sim_opts} (+ speed steps on create2); odometry calibration {calibrate}")
    head = (
        f"{'mission':<26}{'mode':<7}{'result':<14}{'max lat':>9}{'final':>10}"
        f"{'truth max':>10}{'truth fin':>11}"
        f"{'time':>8}{'plan':>8}{'cpu med':>9}{'cpu p99':>9}"
    )
    print(head)
    print("-" * len(head))
    all_ok = True
    for path in paths:
        mission, plan, ref = planned(str(path))
        figures = {}
        for mode, gains in (("closed", TrackingGains()), ("open", TrackingGains(enabled=False))):
            run = run_on_sim(
                path, args.sim_opts, calibrate=calibrate, options=RunOptions(gains=gains), seed=args.seed
            )
            r = run.result
            _, xy, _ = run.truth_arrays()
            samples = np.asarray(plan["samples"], dtype=float)
            truth_max = float(polyline_distance(xy, samples[:, 1:3]).max())
            truth_final = run.truth_goal_error()
            outcome = "goal" if r.ok else f"{r.stop_code} s={r.final_s_m:.2f}"
            figures[mode] = (r.max_lateral_error_m, r.final_position_error_m, truth_max, truth_final, r)
            print(
                f"{path.stem[:25]:<26}{mode:<7}{outcome:<14}{r.max_lateral_error_m * 100:>7.2f}cm"
                f"{r.final_position_error_m * 100:>8.2f}cm"
                f"{truth_max * 100:>8.2f}cm{truth_final * 100:>9.2f}cm"
                f"{r.travel_time_s:>7.2f}s{r.plan_time_s:>7.2f}s{r.step_cpu_median_s * 1e3:>7.3f}ms"
                f"{r.step_cpu_p99_s * 1e3:>7.3f}ms"
            )
        c, o = figures["closed"], figures["open"]
        ratio_lat = o[2] / max(c[2], 1e-9)
        ok = c[4].ok and c[0] <= 0.03 and c[1] <= 0.03 and c[4].step_cpu_p99_s < 1e-3
        all_ok &= ok
        print(
            f"{'':<26}{'':<7}truth path error open/closed = {ratio_lat:.1f}x; "
            f"goals {'met' if ok and ratio_lat >= 5 else 'NOT met'}"
        )
    print("all closed-loop goals met" if all_ok else "some closed-loop goal not met")


if __name__ == "__main__":
    main()
