"""Reading a run log back: summary figures and the planned-against-executed figure (the paper's Fig. 17).

Figures are recomputed from the step lines (not copied from the summary line), so a log cut short by a
crash still reports what happened up to its last step.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from create_vc.braking import braking_distance
from create_vc.errors import InputError
from create_vc.executive.telemetry import FORMAT
from create_vc.files import read_text, write_atomic


@dataclass
class RunData:
    """The parsed log: header, step records, events, the summary and simulator truth when present."""

    source: str
    header: dict[str, Any]
    steps: list[dict[str, Any]]
    summary: dict[str, Any] | None = None
    truth: dict[str, Any] | None = None
    events: list[dict[str, Any]] = field(default_factory=list)

    @property
    def track_steps(self) -> list[dict[str, Any]]:
        return [s for s in self.steps if s.get("phase") == "track"]


def load_run(path: str | os.PathLike[str]) -> RunData:
    """Parse a JSONL run log; InputError naming the file and line on anything malformed."""
    source = os.fspath(path)
    lines = read_text(source, "create-vc run log").splitlines(keepends=True)
    header: dict[str, Any] | None = None
    data = RunData(source, {}, [])
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError as error:
            if number == len(lines) and not line.endswith("\n"):
                break  # a last line cut off by a crash: keep what came before
            raise InputError(
                f"{source}: line {number}: not JSON ({error.msg}); expected a create-vc run log"
            ) from None
        if not isinstance(row, dict) or "kind" not in row:
            raise InputError(f"{source}: line {number}: expected an object with a 'kind'")
        kind = row["kind"]
        if kind == "header":
            if row.get("format") != FORMAT:
                raise InputError(
                    f"{source}: line {number}: format {row.get('format')!r}, expected {FORMAT!r}"
                )
            header = row
        elif header is None:
            raise InputError(f"{source}: line {number}: no header line first; not a create-vc run log")
        elif kind == "step":
            if not isinstance(row.get("t"), (int, float)) or not isinstance(row.get("pose"), list):
                raise InputError(f"{source}: line {number}: step without t or pose")
            data.steps.append(row)
        elif kind == "event":
            data.events.append(row)
        elif kind == "summary":
            data.summary = row
        elif kind == "truth":
            data.truth = row
    if header is None:
        raise InputError(f"{source}: empty or no header line; not a create-vc run log")
    data.header = header
    if not data.steps:
        raise InputError(f"{source}: the log has no steps (the run ended before the loop started)")
    return data


def polyline_distance(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance of each point to a polyline (vectorised over segments, chunked over points)."""
    a, b = path[:-1], path[1:]
    d = b - a
    len2 = np.maximum((d * d).sum(axis=1), 1e-18)
    out = np.empty(len(points))
    for i in range(0, len(points), 256):
        p = points[i : i + 256, None, :]
        t = np.clip(((p - a) * d).sum(axis=2) / len2, 0.0, 1.0)
        foot = a + t[..., None] * d
        out[i : i + 256] = np.sqrt(((p - foot) ** 2).sum(axis=2)).min(axis=1)
    return out


def figures(run: RunData) -> dict[str, Any]:
    """Travel time, max and final tracking error, minimum braking margin (and truth figures if present)."""
    h = run.header
    track = run.track_steps
    goal = h.get("goal")
    last = run.steps[-1]
    out: dict[str, Any] = {
        "mission": h.get("mission"),
        "model": h.get("model"),
        "plan_time": h.get("plan_time"),
    }
    out["result"] = run.summary.get("reason") if run.summary else "no summary line (the run was cut short)"
    out["exit_code"] = run.summary.get("exit_code") if run.summary else None
    if track:
        out["travel_time"] = (
            run.steps[-1]["t"] - run.steps[0]["t"]
        )  # from the first step, start turn included
        out["max_lateral_error"] = max(abs(s.get("lateral_error", 0.0)) for s in track)
        out["final_lateral_error"] = abs(track[-1].get("lateral_error", 0.0))
        decel, reaction = h.get("decel"), h.get("reaction_time", 0.0)
        if decel:
            margins = [
                s["clearance"] - float(braking_distance(s["v_cmd"], decel, reaction or 0.0))
                for s in track
                if s.get("clearance") is not None
            ]
            out["min_braking_margin"] = min(margins) if margins else None
    if goal:
        x, y = last["pose"][0], last["pose"][1]
        out["final_position_error"] = math.hypot(x - goal[0], y - goal[1])
    if run.truth:
        out["truth_final_position_error"] = run.truth.get("final_position_error")
        samples = np.asarray(h.get("samples") or [], dtype=float)
        trace = np.asarray(run.truth.get("trace") or [], dtype=float)
        if len(samples) >= 2 and len(trace):
            out["truth_max_path_error"] = float(polyline_distance(trace[:, 1:3], samples[:, 1:3]).max())
    return out


def format_summary(run: RunData) -> str:
    """The figures as aligned text lines."""
    f = figures(run)

    def mm(key: str) -> str:
        v = f.get(key)
        return "n/a" if v is None else f"{v * 1000:.1f} mm"

    lines = [f"run of {f['mission']} ({f['model']}): {f['result']}"]
    if "travel_time" in f:
        plan = f.get("plan_time")
        lines.append(
            f"travel time            {f['travel_time']:.2f} s" + (f" (plan {plan:.2f} s)" if plan else "")
        )
    lines.append(f"max tracking error     {mm('max_lateral_error')}")
    lines.append(
        f"final tracking error   {mm('final_lateral_error')} lateral, "
        f"{mm('final_position_error')} to the goal"
        " (odometry)"
    )
    lines.append(f"min braking margin     {mm('min_braking_margin')}  (clearance − d(commanded speed))")
    if "truth_final_position_error" in f:
        lines.append(
            f"simulator truth        final position error {mm('truth_final_position_error')}, "
            f"max distance from the planned path {mm('truth_max_path_error')}"
        )
    return "\n".join(lines)


def plot_run(run: RunData, path: str | os.PathLike[str]) -> None:
    """Planned against executed path, and planned against commanded and measured speed; atomic write."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    target = Path(path)
    suffix = target.suffix.lower().lstrip(".") or "png"
    if suffix not in ("png", "pdf", "svg"):
        raise InputError(f"--plot {target}: use a .png, .pdf or .svg file name")
    if not target.parent.exists():
        raise InputError(f"--plot {target}: the folder {target.parent} does not exist")
    h = run.header
    samples = np.asarray(h.get("samples") or [], dtype=float)
    poses = np.asarray([s["pose"] for s in run.steps], dtype=float)
    track = run.track_steps
    fig, (ax_path, ax_speed) = plt.subplots(1, 2, figsize=(12, 5))
    for ring in [h.get("boundary") or [], *(h.get("obstacles") or [])]:
        if ring:
            pts = np.asarray([*ring, ring[0]], dtype=float)
            ax_path.fill(pts[:, 0], pts[:, 1], fill=False, color="0.3", lw=1)
    if len(samples):
        ax_path.plot(samples[:, 1], samples[:, 2], "--", color="tab:blue", label="planned")
    ax_path.plot(poses[:, 0], poses[:, 1], color="tab:orange", label="executed (odometry)")
    if run.truth and run.truth.get("trace"):
        trace = np.asarray(run.truth["trace"], dtype=float)
        ax_path.plot(trace[:, 1], trace[:, 2], color="tab:green", lw=1, label="executed (simulator truth)")
    ax_path.set_aspect("equal")
    ax_path.set_xlabel("x (m)")
    ax_path.set_ylabel("y (m)")
    ax_path.set_title("path")
    ax_path.legend(loc="best", fontsize=8)
    if len(samples):
        ax_speed.plot(samples[:, 0], samples[:, 4], "--", color="tab:blue", label="planned")
    if track:
        t0 = run.steps[0]["t"]  # the first step, like the plan's t = 0 (start turn included)
        t = np.array([s["t"] - t0 for s in track])
        ax_speed.plot(t, [s["v_cmd"] for s in track], color="tab:orange", label="commanded")
        ax_speed.plot(
            t, [s.get("v_meas", 0.0) for s in track], color="tab:red", lw=0.8, label="measured (odometry)"
        )
        ax_speed.plot(
            t,
            [s.get("v_safe", np.nan) for s in track],
            ":",
            color="0.4",
            lw=0.8,
            label="braking monitor limit",
        )
    ax_speed.set_ylim(0.0, max(0.05, 1.15 * (float(samples[:, 4].max()) if len(samples) else 0.5)))
    ax_speed.set_xlabel("time since the start, start turn included (s)")
    ax_speed.set_ylabel("speed (m/s)")
    ax_speed.set_title("speed")
    ax_speed.legend(loc="best", fontsize=8)
    fig.suptitle(format_summary(run).splitlines()[0], fontsize=10)
    fig.tight_layout()
    try:
        write_atomic(target, lambda stream: fig.savefig(stream, format=suffix, dpi=110), "report figure")
    finally:
        plt.close(fig)
