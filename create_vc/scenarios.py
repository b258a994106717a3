"""The paper's scenarios as mission generators (plain dicts for mission_from_dict, in the file schema).

Each rebuilds a figure of Manor & Rimon (2013) from its description; the paper gives no coordinates,
so the dimensions here are chosen (and explained) to reproduce the qualitative result of the figure.
The YAML files in missions/ are written from these functions (see ``write_missions``), so the two
never drift apart.
"""

from __future__ import annotations

import os
from pathlib import Path

import yaml

from create_vc.files import write_text_atomic

Point = list[float]

# The paper's experiment (§8): a_min = -100 mm/s², a_max = 100 mm/s², r_min = 300 mm, Create 4400.
PAPER_ROBOT: dict[str, object] = {
    "model": "create1",
    "radius": 0.17,
    "max_speed": 0.5,
    "accel": 0.1,
    "decel": 0.1,
    "min_turn_radius": 0.3,
}
DIAMETER_M = 0.34


def rect(x0: float, y0: float, x1: float, y1: float) -> list[Point]:
    """An axis-aligned rectangle, counter-clockwise from (x0, y0)."""
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def _mission(
    name: str,
    boundary: list[Point],
    obstacles: list[list[Point]],
    start: Point,
    goal: Point,
    robot: dict[str, object] | None = None,
) -> dict[str, object]:
    return {
        "name": name,
        "robot": dict(robot or PAPER_ROBOT),
        "world": {"boundary": boundary, "obstacles": obstacles},
        "start": {"x": start[0], "y": start[1], "heading": 0.0},
        "goal": {"x": goal[0], "y": goal[1]},
    }


def paper_experiment() -> dict[str, object]:
    """Fig. 16: three rectangles in a rectangular room; a narrow direct corridor and a wide detour.

    A 5 m × 4.6 m room. Two 2.6 m long blocks leave a 0.41 m corridor between them on the direct line
    from start to goal (0.07 m wider than the robot: v_lim ≈ 0.09 m/s); the third block stands on the
    lower wall and leaves a 0.7 m passage below them (the paper's intermediate trajectory); the wide
    way round goes over the top through a 1.8 m passage (v_lim ≈ 0.38 m/s). Tuned so the realized
    times come close to the paper's 26 s at 0.26 m/s (vc path) against 45 s at 0.08 m/s (shortest).
    """
    corridor, y_mid, x0, x1 = 0.41, 2.0, 1.2, 3.8
    top_block = rect(x0, y_mid + corridor / 2, x1, 2.8)
    low_block = rect(x0, 1.3, x1, y_mid - corridor / 2)
    floor_block = rect(x0, 0.0, x1, 0.6)
    return _mission(
        "paper-experiment",
        rect(0, 0, 5.0, 4.6),
        [top_block, low_block, floor_block],
        [0.6, y_mid],
        [4.4, y_mid],
    )


def office_mission(delta_m: float) -> dict[str, object]:
    """Fig. 11: an empty room on the left, a large table in the right room, passages above and below it.

    The lower passage is W_l = 1.5 robot diameters (0.51 m) wide; the upper one W_u = δ·W_l, where
    ``delta_m`` is the ratio δ = W_u / W_l (≥ 1). A partition wall with a 1 m door separates the rooms.
    The table (1 m × 3.5 m) makes the way over it about 7 m longer than the 1 m lower passage, so the
    geometrically shortest route is the lower one; with these sizes the fastest route switches to the
    upper passage between δ = 3.1 and 3.2 (the paper reports δ ≈ 3).
    """
    if delta_m < 1.0:
        raise ValueError("delta_m (W_u / W_l) must be at least 1")
    w_low = 1.5 * DIAMETER_M
    w_up = delta_m * w_low
    table_x0, table_x1 = 4.0, 5.0
    table_y0, table_y1 = w_low, w_low + 3.5
    height = table_y1 + w_up
    width = table_x1 + 1.5
    wall_x = 3.0
    door_y0, door_y1 = height / 2 - 0.5, height / 2 + 0.5
    obstacles = [
        rect(table_x0, table_y0, table_x1, table_y1),
        rect(wall_x, 0.0, wall_x + 0.1, door_y0),
        rect(wall_x, door_y1, wall_x + 0.1, height),
    ]
    return _mission(
        f"office-delta-{delta_m:g}",
        rect(0, 0, width, height),
        obstacles,
        [1.0, round(height / 2, 6)],
        [table_x1 + 0.75, 0.6],
    )


def _cluster_obstacles(gap: float) -> list[list[Point]]:
    """A 3 m × 3 m block at (3.5..6.5, 2..5) cut into four pieces by a horizontal and a diagonal channel."""
    import shapely

    square = shapely.box(3.5, 2.0, 6.5, 5.0)
    horizontal = shapely.LineString([(3.0, 3.5), (7.0, 3.5)])
    diagonal = shapely.LineString([(CLUSTER_II_START[0], CLUSTER_II_START[1]), CLUSTER_II_GOAL])
    cuts = shapely.union(horizontal, diagonal).buffer(gap / 2, cap_style="flat", join_style="mitre")
    pieces = sorted(shapely.get_parts(square.difference(cuts)), key=lambda p: (p.centroid.y, p.centroid.x))
    out = []
    for piece in pieces:
        ring = shapely.orient_polygons(piece).exterior.coords[:-1]
        out.append([[round(x, 3), round(y, 3)] for x, y in ring])
    return out


# Example (ii): the goal in the upper left corner, seen from the start through the diagonal channel.
CLUSTER_II_GOAL = (1.0, 6.2)
CLUSTER_II_START = (8.5, round(3.5 - (6.2 - 3.5) / (5.0 - 1.0) * (8.5 - 5.0), 3))


def cluster(example: str) -> dict[str, object]:
    """Fig. 14a/b: an obstacle cluster in a rectangular room (two start/goal pairs, same cluster).

    A 10 m × 7 m room; a 3 m × 3 m cluster of four pieces in the middle, split by two crossing channels
    0.5 m wide (v_lim ≈ 0.13 m/s): a horizontal one and a diagonal one. 2 m of open floor lie between
    the cluster and every wall (v_lim up to the 0.5 m/s cap). Example ``"i"``: start and goal on
    opposite sides of the cluster, level with the horizontal channel. Example ``"ii"``: the goal in
    the upper left corner, directly visible from the start through the diagonal channel; the short
    way threads the channel, the fast way goes around the cluster.
    """
    obstacles = _cluster_obstacles(0.5)
    boundary = rect(0, 0, 10, 7)
    if example == "i":
        return _mission("cluster-i", boundary, obstacles, [1.2, 3.5], [8.8, 3.5])
    if example == "ii":
        return _mission("cluster-ii", boundary, obstacles, list(CLUSTER_II_START), list(CLUSTER_II_GOAL))
    raise ValueError("example must be 'i' or 'ii'")


def city_blocks() -> dict[str, object]:
    """Fig. 14c: city blocks in a rectangular boundary, start and goal at opposite corners.

    A 3 × 3 grid of 2.4 m blocks: a 2 m ring road between the blocks and the boundary (v_lim up to the
    cap), 0.6 m inner streets (v_lim ≈ 0.15 m/s), and the central block split along its diagonal by a
    0.5 m alley, the geometrically shortest way from corner to corner.
    """
    import shapely

    ring, street, block, alley = 2.0, 0.6, 2.4, 0.5
    starts = [ring + i * (block + street) for i in range(3)]
    size = starts[-1] + block + ring
    obstacles: list[list[Point]] = []
    for i, x in enumerate(starts):
        for j, y in enumerate(starts):
            if (i, j) != (1, 1):
                obstacles.append(rect(x, y, x + block, y + block))
                continue
            square = shapely.box(x, y, x + block, y + block)
            cut = shapely.LineString([(x - 1, y - 1), (x + block + 1, y + block + 1)])
            halves = square.difference(cut.buffer(alley / 2, cap_style="flat"))
            for half in sorted(shapely.get_parts(halves), key=lambda p: p.centroid.x):
                ring_xy = shapely.orient_polygons(half).exterior.coords[:-1]
                obstacles.append([[round(px, 3), round(py, 3)] for px, py in ring_xy])
    return _mission("city-blocks", rect(0, 0, size, size), obstacles, [0.8, 0.8], [size - 0.8, size - 0.8])


def all_missions() -> dict[str, tuple[dict[str, object], str]]:
    """File name (without .yaml) → (mission dict, header comment), for missions/."""
    office_delta = 3.4
    return {
        "paper_experiment": (
            paper_experiment(),
            "Fig. 16 (the paper's experiment, sect. 8).\n" + _doc(paper_experiment),
        ),
        "office": (
            office_mission(office_delta),
            f"Fig. 11-13 (sect. 7.1), upper passage ratio delta = "
            f"{office_delta:g}, the value of Fig. 12.\n"
            + _doc(office_mission)
            + "\nOther deltas: create_vc.scenarios.office_mission(delta).",
        ),
        "cluster_i": (cluster("i"), "Fig. 14a (sect. 7.2, example i).\n" + _doc(cluster)),
        "cluster_ii": (cluster("ii"), "Fig. 14b (sect. 7.2, example ii).\n" + _doc(cluster)),
        "city_blocks": (city_blocks(), "Fig. 14c (sect. 7.2, city blocks).\n" + _doc(city_blocks)),
    }


def _doc(function: object) -> str:
    """A generator's docstring as plain comment text."""
    import inspect

    text = inspect.getdoc(function) or ""
    return text.replace("``", "")


def write_missions(directory: str | os.PathLike[str]) -> list[Path]:
    """Write every scenario to ``directory``/<name>.yaml (atomically); returns the paths written."""
    out = []
    for name, (mission, comment) in all_missions().items():
        path = Path(directory) / f"{name}.yaml"
        header = (
            f"{comment}\nRobot: Create 1 with the paper's limits (a = 0.1 m/s^2 both ways, "
            "r_min = 0.3 m, radius 0.17 m).\nGenerated by create_vc.scenarios.write_missions; "
            "edit the generator, not this file."
        )
        write_mission(path, mission, header)
        out.append(path)
    return out


def write_mission(path: str | os.PathLike[str], mission: dict[str, object], comment: str) -> None:
    """Write one mission YAML atomically (temp file + os.replace), with a leading comment block."""
    target = Path(path)
    header = "".join(f"# {line}".rstrip() + "\n" for line in comment.strip().splitlines())
    text = header + yaml.safe_dump(mission, sort_keys=False, default_flow_style=None, width=100)
    write_text_atomic(target, text, "mission file")
