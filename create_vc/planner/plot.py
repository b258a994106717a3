"""The plan figure: the room and route coloured by speed, and v(s) against the limit curve (Figs. 12, 15).

Top: walls, obstacles, c-obstacles (obstacles and walls grown by the robot radius + safety margin),
the roadmap, the route's nodes and the path coloured by speed. Bottom: the planned v(s) under the
limit curve min(v_lim, max_speed, √(a_lat·R)), with the shortest route's profile for comparison.
matplotlib (Agg) is imported here only; the PNG is written atomically.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from create_vc.errors import InputError
from create_vc.files import write_atomic

if TYPE_CHECKING:
    from create_vc.planner.planner import Plan


#: Figure formats by file suffix (matplotlib's Agg and vector backends).
PLOT_FORMATS = ("png", "pdf", "svg")


def plot_format(path: str | os.PathLike[str]) -> str:
    """The figure format for ``path`` from its suffix (png when there is none); InputError if unknown."""
    suffix = Path(os.fspath(path)).suffix.lower().lstrip(".")
    fmt = suffix or "png"
    if fmt not in PLOT_FORMATS:
        raise InputError(
            f"{os.fspath(path)}: cannot draw a .{suffix} figure; use one of {', '.join(PLOT_FORMATS)}"
        )
    return fmt


def plot_plan(plan: Plan, path: str | os.PathLike[str]) -> None:
    """Draw the plan figure and write it to ``path`` (format from the suffix, PNG by default)."""
    fmt = plot_format(path)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import shapely
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    ws = plan.workspace
    robot = plan.mission.robot
    tr = plan.trajectory
    fig = Figure(figsize=(9.0, 9.0), layout="constrained")
    ax, axv = fig.subplots(2, 1, height_ratios=[2.2, 1.0])

    # C-space: the part of the room the robot's centre cannot reach (grown walls and obstacles).
    inflate = ws.inflation_m
    boundary = shapely.Polygon(plan.mission.world.boundary)
    reachable = ws.free_space.buffer(-inflate) if inflate > 0 else ws.free_space
    cspace_blocked = boundary.difference(reachable)
    _fill(ax, cspace_blocked, facecolor="#f2c9a0", edgecolor="none", label="c-obstacles (grown by radius)")
    for ob in ws.obstacles:
        _fill(ax, ob, facecolor="#7a7a7a", edgecolor="#333333", label="obstacles")
    xb, yb = boundary.exterior.xy
    ax.plot(xb, yb, color="black", lw=2.0, label="walls")

    for e in plan.roadmap.edges:
        ax.plot(e.points[:, 0], e.points[:, 1], color="#9db4d6", lw=0.7, zorder=2)
    ax.plot([], [], color="#9db4d6", lw=0.7, label="roadmap (GVD)")
    if plan.shortest is not None and plan.shortest_route is not None:
        sp = plan.shortest.state_at_t(np.linspace(0.0, plan.shortest.travel_time_s, 800))
        ax.plot(sp[:, 1], sp[:, 2], color="#555555", lw=1.0, ls="--", zorder=3, label="shortest route")
    nodes = np.asarray(plan.route_points)
    ax.plot(nodes[:, 0], nodes[:, 1], "o", ms=3.5, color="#1f3b73", zorder=4, label="route nodes")

    s = np.linspace(0.0, tr.length_m, max(200, int(tr.length_m / 0.005)))
    xy = tr.pose_at_s(s)[:, :2]
    v = tr.speed_at_s(s)
    segs = np.stack([xy[:-1], xy[1:]], axis=1)
    lc = LineCollection(list(segs), cmap="viridis", linewidths=3.0, zorder=5)
    lc.set_array(0.5 * (v[:-1] + v[1:]))
    lc.set_clim(0.0, robot.max_speed_mps)
    ax.add_collection(lc)
    fig.colorbar(lc, ax=ax, label="speed (m/s)", shrink=0.8)
    st, gl = plan.mission.start, plan.mission.goal
    ax.plot(st.x_m, st.y_m, "s", color="#2ca02c", ms=8, zorder=6, label="start")
    ax.plot(gl.x_m, gl.y_m, "*", color="#d62728", ms=13, zorder=6, label="goal")
    nx_, ny_ = plan.narrowest_point
    ax.plot(nx_, ny_, "x", color="#d62728", ms=8, mew=2, zorder=6, label="narrowest point")
    minx, miny, maxx, maxy = ws.bounds
    pad = 0.03 * max(maxx - minx, maxy - miny)
    ax.set_xlim(minx - pad, maxx + pad)
    ax.set_ylim(miny - pad, maxy + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        f"{plan.mission.name}: {plan.cost} cost, {tr.travel_time_s:.1f} s, {tr.length_m:.2f} m, "
        f"mean {tr.mean_speed_mps:.2f} m/s"
    )
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    ax.legend(
        unique.values(), unique.keys(), loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=5, fontsize=7
    )

    drive = np.r_[np.diff(tr.s) > 0.0, True]
    axv.plot(tr.s[drive], tr.v_limit[drive], color="#f28e2b", lw=1.0, label="limit curve")
    axv.plot(tr.s, tr.v, color="#1f77b4", lw=1.8, label=f"planned v(s) ({tr.travel_time_s:.1f} s)")
    if plan.shortest is not None:
        sh = plan.shortest
        axv.plot(
            sh.s, sh.v, color="#555555", lw=1.0, ls="--", label=f"shortest route ({sh.travel_time_s:.1f} s)"
        )
    axv.set_xlabel("s, distance along the path (m)")
    axv.set_ylabel("v (m/s)")
    axv.set_ylim(0.0, robot.max_speed_mps * 1.08)
    axv.set_xlim(0.0, max(tr.length_m, plan.shortest.length_m if plan.shortest is not None else 0.0))
    axv.grid(alpha=0.3)
    axv.legend(loc="upper right", fontsize=8)

    buffer = io.BytesIO()
    fig.savefig(buffer, format=fmt, dpi=110)
    plt.close("all")
    data = buffer.getvalue()
    write_atomic(path, lambda stream: stream.write(data), "plot")


def _fill(ax, geometry, **style) -> None:  # type: ignore[no-untyped-def]
    """Fill every polygon of a shapely geometry (holes drawn in white)."""
    import shapely

    label = style.pop("label", None)
    for poly in shapely.get_parts(geometry):
        if poly.is_empty or poly.geom_type != "Polygon":
            continue
        x, y = poly.exterior.xy
        ax.fill(x, y, label=label, zorder=1, **style)
        label = None
        for hole in poly.interiors:
            hx, hy = hole.xy
            ax.fill(hx, hy, facecolor="white", edgecolor="none", zorder=1)
