"""Missions: the robot's limits, the room, start and goal, as plain frozen data in SI units.

The loader (``load_mission``) validates a YAML file against the schema in docs/design.md §5.1 and reports
every problem as one line naming the file and the field path.
"""

from __future__ import annotations

import difflib
import itertools
import math
import operator
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import shapely
import shapely.validation
import yaml

from create_vc.errors import InputError
from create_vc.files import MAX_MISSION_BYTES, check_structure, parse_yaml, read_text
from firmware_protocol.robot_spec import MAX_WHEEL_SPEED_MPS

Point = tuple[float, float]
Polygon = tuple[Point, ...]
ModelName = Literal["create1", "create2"]


@dataclass(frozen=True)
class Robot:
    """The robot's model and limits. Lengths in m, speeds in m/s, accelerations in m/s²."""

    model: ModelName = "create2"
    radius_m: float = 0.17
    max_speed_mps: float = 0.5
    accel_mps2: float = 0.1
    decel_mps2: float = 0.1
    reaction_time_s: float = 0.0
    min_turn_radius_m: float = 0.3
    max_lateral_accel_mps2: float | None = None
    safety_margin_m: float = 0.0


@dataclass(frozen=True)
class Pose:
    """A start or goal. ``heading_rad`` is None when the mission leaves it free."""

    x_m: float
    y_m: float
    heading_rad: float | None = None


@dataclass(frozen=True)
class World:
    """The outer wall (a simple polygon) and the obstacles (simple polygons, as written)."""

    boundary: Polygon
    obstacles: tuple[Polygon, ...] = ()


@dataclass(frozen=True)
class Mission:
    """One mission file, validated. ``source`` is the file it came from, for error messages."""

    robot: Robot
    world: World
    start: Pose
    goal: Pose
    name: str = "mission"
    source: str = "<memory>"


# ---------------------------------------------------------------------------------------------------
# Loader: YAML -> validated Mission. Every error is one line "<file>: <field.path>: <problem>".
# ---------------------------------------------------------------------------------------------------

MAX_FIRMWARE_SPEED_MPS = MAX_WHEEL_SPEED_MPS  # OI Drive limit (±500 mm/s) on both models (robot_spec)

# Mission-file key -> (dataclass field, required). Order is the order mission_to_dict writes.
_ROBOT_KEYS: dict[str, tuple[str, bool]] = {
    "model": ("model", False),
    "radius": ("radius_m", True),
    "max_speed": ("max_speed_mps", True),
    "accel": ("accel_mps2", True),
    "decel": ("decel_mps2", True),
    "reaction_time": ("reaction_time_s", False),
    "min_turn_radius": ("min_turn_radius_m", True),
    "max_lateral_accel": ("max_lateral_accel_mps2", False),
    "safety_margin": ("safety_margin_m", False),
}
_TOP_KEYS = {"name": False, "robot": True, "world": True, "start": True, "goal": True}
_WORLD_KEYS = {"boundary": True, "obstacles": False}
_POSE_KEYS = {"x": True, "y": True, "heading": False}
# Two poses closer than this are "the same place": there is nothing to plan.
_SAME_PLACE_M = 1e-3


class FieldChecker:
    """Builds the one-line error messages for one source file (missions; robot_profile extends it)."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, problem: str) -> InputError:
        where = f"{self.source}: {path}: " if path else f"{self.source}: "
        return InputError(where + problem)

    def mapping(self, value: object, path: str, keys: dict[str, bool]) -> dict[str, object]:
        """Check ``value`` is a mapping with only ``keys`` and all the required ones."""
        if not isinstance(value, dict):
            raise self.fail(path, f"expected a mapping with keys {', '.join(keys)}, got {value_kind(value)}")
        for key in value:
            if not isinstance(key, str) or key not in keys:
                hint = difflib.get_close_matches(str(key), list(keys), n=1)
                expected = f" (expected one of: {', '.join(keys)})"
                suggestion = f"; did you mean '{hint[0]}'?" if hint else expected
                raise self.fail(_join(path, str(key)), f"unknown key{suggestion}")
        missing = [key for key, required in keys.items() if required and key not in value]
        if len(missing) == 1:
            raise self.fail(_join(path, missing[0]), "missing required field")
        if missing:  # all at once, so a new mission does not take one run per field
            raise self.fail(path, f"missing required fields: {', '.join(missing)}")
        return value

    def number(self, value: object, path: str) -> float:
        """A finite real number (ints allowed, booleans not)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(path, f"expected a number, got {value_kind(value)}")
        try:
            number = float(value)
        except OverflowError:
            raise self.fail(path, "expected a finite number, got a number too large for a float") from None
        if not math.isfinite(number):
            raise self.fail(path, f"expected a finite number, got {value}")
        return number

    def point(self, value: object, path: str) -> Point:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise self.fail(path, f"expected a point [x, y], got {value_kind(value)}")
        return (self.number(value[0], f"{path}[0]"), self.number(value[1], f"{path}[1]"))

    def polygon(self, value: object, path: str) -> Polygon:
        """A simple polygon: at least 3 distinct vertices, no self-intersection, non-zero area."""
        ring = self.ring(value, path)
        problem = self.shape_problem(shapely.Polygon(ring))
        if problem is not None:
            raise self.fail(path, problem)
        return ring

    @staticmethod
    def shape_problem(shape: shapely.Polygon, valid: bool | None = None, area: float | None = None
                      ) -> str | None:
        """Why ``shape`` is not a simple polygon of non-zero area (None: it is). ``valid`` and ``area``,
        when given, are shapely.is_valid and shapely.area of it computed for many shapes at once."""
        if not (shape.is_valid if valid is None else valid):
            reason = shapely.validation.explain_validity(shape)
            return f"not a simple polygon ({_describe_invalid(reason)})"
        if (shape.area if area is None else area) <= 1e-12:
            return "polygon has zero area"
        return None

    def ring(self, value: object, path: str) -> Polygon:
        """The vertices of a polygon: at least 3 distinct ones, repeats dropped (shape not checked)."""
        if not isinstance(value, (list, tuple)):
            raise self.fail(path, f"expected a list of [x, y] points, got {value_kind(value)}")
        if set(map(type, value)) == {list} and set(map(len, value)) == {2} and set(
                map(type, itertools.chain.from_iterable(value))) == {float} and all(
                map(math.isfinite, itertools.chain.from_iterable(value))):
            # Every vertex a list of two finite floats (what number() and point() accept and return
            # unchanged): built directly, without two checks and three path strings per vertex, and
            # tested by C-level maps rather than a generator step per vertex (issue 17).
            points: list[Point] = list(map(tuple, value))
        else:
            points = [self.point(p, f"{path}[{i}]") for i, p in enumerate(value)]
        # A repeated closing vertex and repeated consecutive vertices carry no information: drop them.
        # (The last vertex kept always equals the one before the current, so each vertex is compared
        # with its predecessor in the list.)
        ring = points[:1] + list(itertools.compress(points[1:], map(operator.ne, points[1:], points)))
        if len(ring) > 1 and ring[0] == ring[-1]:
            ring.pop()
        if len(ring) < 3:
            raise self.fail(path, f"a polygon needs at least 3 distinct vertices, got {len(ring)}")
        return tuple(ring)

    def positive(self, value: object, path: str, allow_zero: bool = False) -> float:
        number = self.number(value, path)
        if number < 0 or (number == 0 and not allow_zero):
            raise self.fail(path, f"must be {'>= 0' if allow_zero else '> 0'}, got {number:g}")
        return number


def value_kind(value: object) -> str:
    """What a YAML value is, for an error message ("a string ('x')", "a list of 3 items")."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, str):
        return f"a string ({value!r})" if len(value) < 40 else "a string"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)} items"
    return type(value).__name__


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _describe_invalid(reason: str) -> str:
    """Turn GEOS's 'Self-intersection[1 2]' into 'self-intersection at (1, 2)'."""
    match = re.match(r"\s*([A-Za-z -]+)\[([-+0-9.eE]+) ([-+0-9.eE]+)\]", reason)
    if match:
        return f"{match.group(1).strip().lower()} at ({float(match.group(2)):g}, {float(match.group(3)):g})"
    return reason.lower()


def _check_robot(check: FieldChecker, data: object) -> Robot:
    raw = check.mapping(data, "robot", {key: req for key, (_, req) in _ROBOT_KEYS.items()})
    fields: dict[str, object] = {}
    model = raw.get("model", "create2")
    if model not in ("create1", "create2"):
        raise check.fail("robot.model", f"expected create1 or create2, got {value_kind(model)}")
    fields["model"] = model
    for key in ("radius", "accel", "decel"):
        fields[_ROBOT_KEYS[key][0]] = check.positive(raw[key], f"robot.{key}")
    speed = check.positive(raw["max_speed"], "robot.max_speed")
    if speed > MAX_FIRMWARE_SPEED_MPS:
        raise check.fail(
            "robot.max_speed", f"{speed:g} m/s exceeds the firmware limit of {MAX_FIRMWARE_SPEED_MPS:g} m/s"
        )
    fields["max_speed_mps"] = speed
    fields["min_turn_radius_m"] = check.positive(raw["min_turn_radius"], "robot.min_turn_radius", True)
    for key in ("reaction_time", "safety_margin"):
        if raw.get(key) is not None:
            fields[_ROBOT_KEYS[key][0]] = check.positive(raw[key], f"robot.{key}", True)
    if raw.get("max_lateral_accel") is not None:
        fields["max_lateral_accel_mps2"] = check.positive(raw["max_lateral_accel"], "robot.max_lateral_accel")
    return Robot(**fields)  # type: ignore[arg-type]


def _check_world(check: FieldChecker, data: object) -> tuple[World, list[shapely.Polygon]]:
    """The world, and its obstacles as shapely polygons (for the pose checks).

    The obstacles' shapes are checked all at once (shapely's vectorized is_valid, area and covers:
    6x faster on a 10,000-vertex world, issue 17), reporting the first problem in file order as the
    one-by-one checks did: an obstacle's vertex list, then its shape, then where it lies.
    """
    raw = check.mapping(data, "world", _WORLD_KEYS)
    boundary = check.polygon(raw["boundary"], "world.boundary")
    obstacles_raw = raw.get("obstacles")
    if obstacles_raw is None:
        obstacles_raw = []
    if not isinstance(obstacles_raw, list):
        raise check.fail("world.obstacles", f"expected a list of polygons, got {value_kind(obstacles_raw)}")
    rings: list[Polygon] = []
    for i, o in enumerate(obstacles_raw):
        try:
            rings.append(check.ring(o, f"world.obstacles[{i}]"))
        except InputError:
            _first_shape_problem(check, rings)  # an earlier obstacle's shape problem comes first
            raise
    shapes = _first_shape_problem(check, rings)
    obstacles = tuple(rings)
    outer = shapely.Polygon(boundary)
    grown = outer.buffer(1e-9)
    shapely.prepare(grown)
    shapely.prepare(outer)
    # Obstacles inside the boundary pass both tests below; only the others are looked at one by one.
    contained = shapely.contains(outer, shapes) if shapes else []
    for i in (i for i, inside in enumerate(contained) if not inside):
        shape, obstacle = shapes[i], obstacles[i]
        if not outer.intersects(shape) or outer.intersection(shape).area <= 1e-12:
            raise check.fail(f"world.obstacles[{i}]", "lies outside world.boundary")
        if not grown.covers(shape):
            outside = next((j for j, p in enumerate(obstacle) if not grown.covers(shapely.Point(p))), None)
            detail = f" (vertex [{outside}] is outside)" if outside is not None else ""
            raise check.fail(f"world.obstacles[{i}]", f"extends outside world.boundary{detail}")
    return World(boundary=boundary, obstacles=obstacles), shapes


def _first_shape_problem(check: FieldChecker, rings: list[Polygon]) -> list[shapely.Polygon]:
    """The rings as shapely polygons; raises the first one's shape problem (check.shape_problem)."""
    if not rings:
        return []
    counts = [len(r) for r in rings]
    coords = [p for r in rings for p in r]
    index = [i for i, n in enumerate(counts) for _ in range(n)]
    shapes = list(shapely.polygons(shapely.linearrings(coords, indices=index)))
    valid, area = shapely.is_valid(shapes), shapely.area(shapes)
    for i in (i for i, (ok, a) in enumerate(zip(valid, area, strict=True)) if not ok or a <= 1e-12):
        problem = check.shape_problem(shapes[i], bool(valid[i]), float(area[i]))
        if problem is not None:
            raise check.fail(f"world.obstacles[{i}]", problem)
    return shapes


def _check_pose(check: FieldChecker, data: object, path: str) -> Pose:
    raw = check.mapping(data, path, _POSE_KEYS)
    x = check.number(raw["x"], f"{path}.x")
    y = check.number(raw["y"], f"{path}.y")
    heading = raw.get("heading")
    heading_deg = None if heading is None else check.number(heading, f"{path}.heading")
    if heading_deg is not None and looks_like_radians(heading_deg):
        print(
            f"create-vc: warning: {check.source}: {path}.heading: {heading_deg:g} is read as degrees; if you "
            f"meant {heading_deg:g} rad, write {math.degrees(heading_deg):.0f}",
            file=sys.stderr,
        )
    heading_rad = None if heading_deg is None else math.radians(heading_deg)
    return Pose(x_m=x, y_m=y, heading_rad=heading_rad)


def looks_like_radians(heading_deg: float) -> bool:
    """A heading in degrees that is probably radians typed by mistake: not whole, and within ±2π."""
    return heading_deg != round(heading_deg) and abs(heading_deg) <= 2.0 * math.pi


def _check_pose_room(
    check: FieldChecker, pose: Pose, path: str, world: World, robot: Robot, shapes: list[shapely.Polygon]
) -> None:
    """The robot's disc at ``pose`` must lie in the free space, clear of every wall and obstacle."""
    point = shapely.Point(pose.x_m, pose.y_m)
    where = f"({pose.x_m:g}, {pose.y_m:g})"
    outer = shapely.Polygon(world.boundary)
    if not outer.contains(point):
        raise check.fail(path, f"{where} is outside world.boundary")
    need = robot.radius_m + robot.safety_margin_m
    margin = f"robot radius {robot.radius_m:g} m" + (
        f" + safety margin {robot.safety_margin_m:g} m" if robot.safety_margin_m else ""
    )
    inside = shapely.covers(shapes, point) if shapes else []
    for i, covered in enumerate(inside):
        if covered:
            raise check.fail(path, f"{where} is inside world.obstacles[{i}]")
    gaps = [("world.boundary", float(outer.exterior.distance(point)))]
    gaps.extend((f"world.obstacles[{i}]", float(d)) for i, d in enumerate(shapely.distance(shapes, point)))
    name, gap = min(gaps, key=lambda item: item[1])
    if gap < need:
        raise check.fail(path, f"{where} is {gap:.3f} m from {name}, closer than the {margin}")


def mission_from_dict(data: object, source: str) -> Mission:
    """Validate a parsed mission (as from yaml.safe_load) and build the Mission; ``source`` names it."""
    check = FieldChecker(source)
    if data is None:
        raise check.fail("", "empty mission file")
    raw = check.mapping(data, "", _TOP_KEYS)
    name_raw = raw.get("name")
    if name_raw is None:
        name = Path(source).stem if source and not source.startswith("<") else "mission"
    elif isinstance(name_raw, (str, int, float)) and not isinstance(name_raw, bool):
        name = str(name_raw)
    else:
        raise check.fail("name", f"expected a string, got {value_kind(name_raw)}")
    robot = _check_robot(check, raw["robot"])
    world, shapes = _check_world(check, raw["world"])
    start = _check_pose(check, raw["start"], "start")
    goal = _check_pose(check, raw["goal"], "goal")
    _check_pose_room(check, start, "start", world, robot, shapes)
    _check_pose_room(check, goal, "goal", world, robot, shapes)
    if math.hypot(goal.x_m - start.x_m, goal.y_m - start.y_m) < _SAME_PLACE_M:
        raise check.fail("goal", "is at the start: there is nothing to plan")
    return Mission(robot=robot, world=world, start=start, goal=goal, name=name, source=source)


_BASE_LOADER: type = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_FLOAT_TAG = "tag:yaml.org,2002:float"
_INT_TAG = "tag:yaml.org,2002:int"
_STR_TAG = "tag:yaml.org,2002:str"
_SEQ_TAG = "tag:yaml.org,2002:seq"
#: Plain decimals: what the YAML 1.1 float resolver (checked first for these characters) matches anyway.
_PLAIN_DECIMAL = re.compile(r"-?[0-9]+\.[0-9]+\Z")


class _MissionLoader(_BASE_LOADER):  # type: ignore[misc, valid-type]
    """libyaml's safe loader (PyYAML's own if it lacks libyaml) with a lean path for the bulk of a world.

    Same data as the safe loader: plain decimals resolve to float without trying every resolver,
    float/int/str scalars and plain sequences are built directly (anything float() or the decimal test
    does not take, e.g. ``.inf``, ``1:30``, ``0x1A`` or ``012``, goes to the safe constructor), and a
    sequence is registered before its items so aliases and self-references share it as before.
    Loading a 10,000-vertex world took 0.22 s in the safe loader, most of it per-scalar dispatch (issue 17).
    """

    def resolve(self, kind: type, value: str | None, implicit: tuple[bool, bool]) -> str:
        if kind is yaml.ScalarNode and implicit[0] and value is not None and _PLAIN_DECIMAL.match(value):
            return _FLOAT_TAG
        return str(super().resolve(kind, value, implicit))

    def construct_object(self, node: yaml.Node, deep: bool = False) -> object:
        known = self.constructed_objects
        if node in known:
            return known[node]
        kind, tag = type(node), node.tag
        if kind is yaml.ScalarNode:
            text = node.value
            if tag == _FLOAT_TAG:
                try:
                    value: object = float(text)
                except ValueError:
                    return super().construct_object(node, deep)
            elif tag == _INT_TAG and text.isascii() and text.isdigit() and (text[0] != "0" or len(text) == 1):
                value = int(text)
            elif tag == _STR_TAG:
                value = text
            else:
                return super().construct_object(node, deep)
            known[node] = value
            return value
        if kind is yaml.SequenceNode and tag == _SEQ_TAG:
            items: list[object] = []
            known[node] = items
            items.extend([self.construct_object(child, deep) for child in node.value])
            return items
        return super().construct_object(node, deep)


#: The mission loader: libyaml's safe loader when PyYAML has it (20x faster on a 10,000-vertex world),
#: else the Python one, with the lean path of _MissionLoader.
_SAFE_LOADER = _MissionLoader


def load_mission(path: str | os.PathLike[str]) -> Mission:
    """Read and validate a mission YAML file; raises InputError with a one-line message on any problem."""
    source = os.fspath(path)
    text = read_text(source, "mission file", max_bytes=MAX_MISSION_BYTES)
    return mission_from_dict(parse_mission_text(text, source), source)


def parse_mission_text(text: str, source: str) -> object:
    """The mission file's YAML data (as ``parse_yaml`` with the mission loader gives it, errors included).

    A large world's obstacles in yaml.safe_dump's block layout (one plain decimal per line) are most of
    the file and cost YAML about 0.1 s per 10,000 vertices; when ``_split_obstacles`` can read them
    exactly, YAML only reads the rest (issue 17). Anything else, and any error, goes to YAML whole.
    """
    split = _split_obstacles(text)
    if split is not None:
        rest, obstacles = split
        try:
            check_structure(text, source, "mission file")
            data = yaml.load(rest, Loader=_SAFE_LOADER)  # noqa: S506 - the safe mission loader
        except (InputError, yaml.YAMLError, RecursionError, ValueError, OverflowError):
            data = None
        world = data.get("world") if isinstance(data, dict) else None
        if isinstance(world, dict) and "obstacles" in world and world["obstacles"] is None:
            world["obstacles"] = obstacles
            return data
    return parse_yaml(text, source, "mission file", _SAFE_LOADER)


#: Characters that would let a line of a mission mean something other than its layout shows (quotes,
#: comments, flow collections, block scalars, anchors, aliases, tags, directives, complex keys, tabs).
_NOT_PLAIN = frozenset("\"'#[]{}|>&*!%@`?\t\r")
#: yaml.safe_dump's lines of a block sequence of plain decimals: indentation, one or more "- ", a number.
_BLOCK_LINES = re.compile(r"(?: *(?:- )+-?[0-9]+\.[0-9]+\n)+")
_OBSTACLES_KEY = "\n  obstacles:\n"
#: The same characters as one regular-expression class (one C scan of the text, not a set lookup per
#: character).
_NOT_PLAIN_CHAR = re.compile("[" + re.escape("".join(sorted(_NOT_PLAIN))) + "]")
_DECIMAL = r"-?[0-9]+\.[0-9]+"
#: The usual obstacles block: polygons of [x, y] pairs, each polygon's first vertex on a "  - - - x"
#: line, the others on "    - - x" lines, every y on a "      - y" line.
_RINGS_OF_PAIRS = re.compile(
    rf"(?:  - - - {_DECIMAL}\n      - {_DECIMAL}\n(?:    - - {_DECIMAL}\n      - {_DECIMAL}\n)*)+"
)


def _split_obstacles(text: str) -> tuple[str, list[object]] | None:
    """(the text with the value of ``world.obstacles`` left empty, that value) when the value is a block
    of polygons of [x, y] pairs of plain decimals in yaml.safe_dump's layout (_RINGS_OF_PAIRS), and
    nothing in the text could make those lines mean anything else; None otherwise (YAML reads it all).

    The key must be at column 2 under the top-level ``world:``, once, and the block must end where a key
    of the same or an outer mapping (or the text) begins; a further block line after it (some other
    nesting) sends the text to YAML.
    """
    if _NOT_PLAIN_CHAR.search(text) is not None or text.startswith(("---", "...")) or "\n---" in text \
            or "\n..." in text:  # a document marker at the start of a line
        return None
    at = text.find(_OBSTACLES_KEY)
    if at < 0 or text.count("obstacles") != 1:  # (a second key would win in YAML)
        return None
    outer = re.findall(r"(?m)^\S.*$", text[: at + 1])
    if not outer or outer[-1] != "world:":
        return None
    body = at + len(_OBSTACLES_KEY)
    block = _RINGS_OF_PAIRS.match(text, body)
    if block is None or _BLOCK_LINES.match(text, block.end()) is not None:
        return None
    after = text[block.end() : block.end() + 3]
    if after and not (after[0] not in " -\n" or after[:2] == "  " and after[2:3] not in ("", " ", "-")):
        return None  # the next line is neither a key at column 0 or 2 nor the end of the text
    return text[:body] + text[block.end() :], _rings_of_pairs(block.group())


def _rings_of_pairs(block: str) -> list[object]:
    """The lines ``block`` of _split_obstacles, exactly polygons of [x, y] pairs in yaml.safe_dump's
    layout (a whole match of _RINGS_OF_PAIRS), read as YAML reads them.

    In that layout "  - - - " starts a polygon and occurs nowhere else (the other lines start with four
    or six spaces, and a third "-" after "  - - " is a number's sign, followed by a digit, not a space),
    and each vertex takes two lines, so the numbers taken in order, paired and cut at the polygon starts
    are YAML's lists, with the float() of the same strings that YAML's float resolver takes.
    """
    # Without its "- " markers the block is its numbers and whitespace ("- -1.5": the sign stays).
    values = list(map(float, block.replace("- ", "").split()))
    pairs = [[x, y] for x, y in zip(values[0::2], values[1::2], strict=True)]
    rings: list[object] = []
    start = 0
    for polygon in block.split("  - - - ")[1:]:
        end = start + polygon.count("\n") // 2
        rings.append(pairs[start:end])
        start = end
    return rings


def _pose_to_dict(pose: Pose) -> dict[str, float]:
    out = {"x": pose.x_m, "y": pose.y_m}
    if pose.heading_rad is not None:
        out["heading"] = math.degrees(pose.heading_rad)
    return out


def mission_to_dict(mission: Mission) -> dict[str, object]:
    """The mission as plain data in the file schema (degrees for headings); mission_from_dict inverts it."""
    robot: dict[str, object] = {}
    for key, (field, _) in _ROBOT_KEYS.items():
        robot[key] = getattr(mission.robot, field)
    return {
        "name": mission.name,
        "robot": robot,
        "world": {
            "boundary": [list(p) for p in mission.world.boundary],
            "obstacles": [[list(p) for p in o] for o in mission.world.obstacles],
        },
        "start": _pose_to_dict(mission.start),
        "goal": _pose_to_dict(mission.goal),
    }
