"""The plan file (JSON, "create-vc/plan@1"): writing it atomically and loading it back, validated.

A plan file is self-contained: the mission it came from, the geometry (lines, arcs, turns in place),
the timed samples [t, x, y, heading, v] at most 0.05 s apart and the certificate, so the executive can
drive it without re-planning. Angles are radians (CCW, world frame), lengths m, speeds m/s, times s.

Segment kinds: {kind: line, start, end}; {kind: arc, center, radius, start_angle, sweep} (start_angle
is the polar angle of the arc's first point about the centre, sweep signed, CCW > 0); {kind: turn, at,
start_heading, sweep} for a turn in place at rest (no length).
"""

from __future__ import annotations

import gc
import itertools
import json
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from create_vc.errors import InputError
from create_vc.files import MAX_PLAN_BYTES, parse_json, read_text, write_atomic
from create_vc.geometry import ArcSegment, LineSegment, Segment, TurnInPlace
from create_vc.mission import Mission, mission_from_dict, mission_to_dict
from create_vc.safety import SafetyModel

if TYPE_CHECKING:
    from create_vc.planner import Plan

PLAN_FORMAT = "create-vc/plan@1"
#: Largest time between samples the file promises (s), with rounding slack when loading.
MAX_SAMPLE_GAP_S = 0.05
_DIGITS = 6
#: Consecutive segments must join within this (m) when loading (rounding to 1e-6 leaves ~1e-6).
_JOIN_TOL_M = 1e-4


def _r(x: float) -> float:
    """Round to 1e-6 (µm, µs, µrad): far below anything the robot resolves."""
    return round(float(x), _DIGITS) + 0.0  # + 0.0 turns −0.0 into 0.0


def _pt(p: Any) -> list[float]:
    return [_r(p[0]), _r(p[1])]


def rounded_rows(values: NDArray[np.float64]) -> list[list[float]]:
    """``[[_r(x) for x in row] for row in values]`` for a 2-D array, the same floats, 4x faster.

    Python's round(x, 6) is the double nearest to x rounded half-even to 6 decimals, exactly.
    rint(x·10⁶)/10⁶ is that double whenever x·10⁶ (as computed, within half an ulp) is farther than
    10⁻⁶ plus 2 ulps from a half-integer (then rint gets the exact integer, and one correctly rounded
    division gives the nearest double); the few others, and anything non-finite or beyond 10⁹, are
    rounded by Python (issue 17).
    """
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return x.tolist()  # type: ignore[no-any-return]
    with np.errstate(invalid="ignore", over="ignore"):  # inf and NaN go to Python's round below
        scaled = x * 10.0**_DIGITS
        # frac − 0.5 is exact below 2**52; the window covers the product's rounding at any size.
        near_tie = np.abs(scaled - np.floor(scaled) - 0.5) < 1e-6 + np.abs(scaled) * 2.0**-50
        out = np.rint(scaled) / 10.0**_DIGITS + 0.0  # + 0.0: −0.0 becomes 0.0, as in _r
    unsure = near_tie | ~(np.abs(x) < 1e9)
    rows: list[list[float]] = out.tolist()
    for i, j in zip(*np.nonzero(unsure), strict=True):
        rows[i][j] = _r(float(x[i, j]))
    return rows


def segment_to_dict(seg: Segment) -> dict[str, object]:
    """One segment as plan-file JSON data."""
    if isinstance(seg, LineSegment):
        return {"kind": "line", "start": _pt(seg.start), "end": _pt(seg.end)}
    if isinstance(seg, ArcSegment):
        return {
            "kind": "arc",
            "center": _pt(seg.center),
            "radius": _r(seg.radius_m),
            "start_angle": _r(seg.start_angle_rad),
            "sweep": _r(seg.sweep_rad),
        }
    return {
        "kind": "turn",
        "at": _pt(seg.at),
        "start_heading": _r(seg.start_heading_rad),
        "sweep": _r(seg.sweep_rad),
    }


def plan_safety(plan: Plan) -> SafetyModel:
    """The model the plan was certified under (a hand-built Plan without one: the paper's model)."""
    return plan.safety if plan.safety is not None else SafetyModel.paper(plan.mission.robot)


def plan_to_dict(plan: Plan) -> dict[str, object]:
    """The plan as the JSON data of the "create-vc/plan@1" contract (docs/design.md §5.2)."""
    tr = plan.trajectory
    samples = tr.sample(MAX_SAMPLE_GAP_S)
    data: dict[str, object] = {
        "format": PLAN_FORMAT,
        "mission": mission_to_dict(plan.mission),
        "cost": plan.cost,
        "travel_time": _r(tr.travel_time_s),
        "length": _r(tr.length_m),
        "max_speed": _r(tr.max_speed_mps),
        "mean_speed": _r(tr.mean_speed_mps),
        "route": [_pt(p) for p in plan.route_points],
        "narrowest": {"at": _pt(plan.narrowest_point), "clearance": _r(plan.narrowest_clearance_m)},
        "segments": [segment_to_dict(g) for g in tr.segments],
        "samples": rounded_rows(samples),
        "certificate": _jsonable(plan.certificate.to_dict()),
        "safety": _jsonable(plan_safety(plan).to_dict()),
    }
    if plan.shortest is not None:
        sh = plan.shortest
        data["shortest"] = {
            "travel_time": _r(sh.travel_time_s),
            "length": _r(sh.length_m),
            "max_speed": _r(sh.max_speed_mps),
            "mean_speed": _r(sh.mean_speed_mps),
        }
    return data


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return _r(f) if math.isfinite(f) else None
    return value


class _NotPlain(Exception):
    """A value _indented_json does not render itself (json.dumps then does the whole document)."""


def _indented_json(value: Any, depth: int = 0) -> str:
    """``json.dumps(value, indent=1, allow_nan=False)``, the same text, for plain JSON data.

    json's indenting encoder is pure Python and walks every number (1 s per 100,000); here lists of
    floats (the samples, the obstacle rings: most of a plan file) are joined in one go. Raises
    _NotPlain for anything but str keys, str, bool, None, int, finite float, list, tuple and dict.
    """
    inner = "\n" + " " * (depth + 1)
    if isinstance(value, (list, tuple)):
        if not value:
            return "[]"
        rows = _float_rows(value, depth + 1)
        if rows is None:
            rows = _nested_float_rows(value, depth + 1)
        if rows is not None:
            return "[" + inner + ("," + inner).join(rows) + "\n" + " " * depth + "]"
        if all(type(x) is float for x in value):
            if not all(math.isfinite(x) for x in value):
                raise _NotPlain
            items: Iterable[str] = map(float.__repr__, value)
        else:
            items = (_indented_json(x, depth + 1) for x in value)
        return "[" + inner + ("," + inner).join(items) + "\n" + " " * depth + "]"
    if isinstance(value, dict):
        if not value:
            return "{}"
        if not all(type(k) is str for k in value):
            raise _NotPlain
        return ("{" + inner + ("," + inner).join(json.dumps(k) + ": " + _indented_json(v, depth + 1)
                                                 for k, v in value.items()) + "\n" + " " * depth + "}")
    if value is None or value is True or value is False or type(value) in (str, int):
        return json.dumps(value)
    if type(value) is float and math.isfinite(value):
        return float.__repr__(value)
    raise _NotPlain


def _float_rows(value: list[Any] | tuple[Any, ...], depth: int) -> list[str] | None:
    """Each item of ``value`` rendered at ``depth`` when every item is a non-empty list of finite
    floats (the samples, a ring's points), else None: the same text as item by item, in one pass.

    Rows of one length (all of them in a plan file) are rendered by one %-format of a template of
    ``%r`` fields (repr of a float is float.__repr__), 2x faster than joining each row (issue 17).
    """
    if set(map(type, value)) != {list} or not all(value):  # (lists are true when not empty)
        return None
    flat = list(itertools.chain.from_iterable(value))
    if set(map(type, flat)) != {float} or not all(map(math.isfinite, flat)):
        return None
    inner = ",\n" + " " * (depth + 1)
    head = "[\n" + " " * (depth + 1)
    tail = "\n" + " " * depth + "]"
    width = len(value[0])
    if set(map(len, value)) == {width}:
        row_template = head + inner.join(["%r"] * width) + tail
        between = ",\n" + " " * depth  # what the caller puts between rows
        return [between.join([row_template] * len(value)) % tuple(flat)]
    return [head + inner.join(map(float.__repr__, row)) + tail for row in value]


def _nested_float_rows(value: list[Any] | tuple[Any, ...], depth: int) -> list[str] | None:
    """``value``'s items rendered at ``depth`` (as one string) when each is a non-empty list of rows
    that _float_rows renders (the obstacle rings), else None: the same text, by one %-format for
    all of them instead of one _float_rows call per ring (issue 17)."""
    if set(map(type, value)) != {list} or not all(value):
        return None
    rows = list(itertools.chain.from_iterable(value))
    if set(map(type, rows)) != {list} or not all(rows):
        return None
    flat = list(itertools.chain.from_iterable(rows))
    if set(map(type, flat)) != {float} or not all(map(math.isfinite, flat)):
        return None
    field_sep = ",\n" + " " * (depth + 2)
    cell = {w: "[\n" + " " * (depth + 2) + field_sep.join(["%r"] * w) + "\n" + " " * (depth + 1) + "]"
            for w in set(map(len, rows))}
    row_sep = ",\n" + " " * (depth + 1)
    items = ["[\n" + " " * (depth + 1) + row_sep.join([cell[len(r)] for r in item]) + "\n" + " " * depth + "]"
             for item in value]
    return [(",\n" + " " * depth).join(items) % tuple(flat)]


def _plan_json(data: dict[str, object]) -> str:
    """The plan file's text: ``json.dumps(data, indent=1, allow_nan=False)``, rendered fast when plain."""
    try:
        return _indented_json(data)
    except _NotPlain:
        return json.dumps(data, indent=1, allow_nan=False)


def write_plan(plan: Plan, path: str | os.PathLike[str]) -> None:
    """Write the plan file atomically (the JSON is fully built before the file is touched).

    The cyclic garbage collector is paused while the text is built: its collections, triggered by the
    many small lists, rescan the whole plan in memory each time (half the writing time).
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        text = _plan_json(plan_to_dict(plan)).encode("utf-8") + b"\n"
    finally:
        if enabled:
            gc.enable()
    write_atomic(path, lambda stream: stream.write(text), "plan file")


# ------------------------------------------------------------------------------------------ load


@dataclass(frozen=True)
class PlanFile:
    """A loaded, validated plan file: the one hand-off from the planner to the executive and the script.

    ``segments`` are the geometry types (create_vc.geometry: LineSegment, ArcSegment, TurnInPlace) in
    driving order; ``samples`` rows are [t, x, y, heading, v]; ``certificate`` is the planner's
    Certificate.to_dict() (``ok`` is always true here: an uncertified file does not load); ``raw`` is
    the validated JSON data, for fields no consumer needs typed (``cost``, ``shortest``); ``safety`` is
    the SafetyModel the plan was certified under (a file from before the model was recorded: the
    paper's model, the only one such files were certified under).
    """

    mission: Mission
    segments: tuple[Segment, ...]
    samples: NDArray[np.float64]
    travel_time_s: float
    length_m: float
    max_speed_mps: float
    mean_speed_mps: float
    route: tuple[tuple[float, float], ...]
    certificate: dict[str, Any]
    raw: dict[str, Any]
    source: str
    safety: SafetyModel | None = None


class _Reader:
    """Field access that names the file and the field path in every error."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, what: str) -> InputError:
        return InputError(f"{self.source}: {path}: {what}" if path else f"{self.source}: {what}")

    def mapping(self, value: Any, path: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(path, f"expected a mapping, got {type(value).__name__}")
        return value

    def key(self, data: dict[str, Any], key: str, path: str) -> Any:
        if key not in data:
            raise self.fail(f"{path}.{key}" if path else key, "missing")
        return data[key]

    def number(self, value: Any, path: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(path, f"expected a finite number, got {value!r}")
        return float(value)

    def point(self, value: Any, path: str) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail(path, "expected a point [x, y]")
        return (self.number(value[0], f"{path}[0]"), self.number(value[1], f"{path}[1]"))

    def sequence(self, value: Any, path: str) -> list[Any]:
        if not isinstance(value, list):
            raise self.fail(path, f"expected a list, got {type(value).__name__}")
        return value


def segment_from_dict(value: Any, source: str, path: str = "segment") -> Segment:
    """One segment's plan-file JSON data as its geometry type; InputError naming ``source`` and ``path``."""
    return _segment_from_dict(_Reader(source), value, path)


def _segment_from_dict(rd: _Reader, value: Any, path: str) -> Segment:
    data = rd.mapping(dict(value) if isinstance(value, Mapping) else value, path)
    kind = rd.key(data, "kind", path)
    fields = {"line": {"kind", "start", "end"}, "arc": {"kind", "center", "radius", "start_angle", "sweep"}}
    fields["turn"] = {"kind", "at", "start_heading", "sweep"}
    if not isinstance(kind, str) or kind not in fields:
        raise rd.fail(f"{path}.kind", f"expected line, arc or turn, got {kind!r}")
    extra = sorted(set(data) - fields[kind])
    if extra:
        raise rd.fail(f"{path}.{extra[0]}", f"unknown key for a {kind} segment")
    if kind == "line":
        seg: Segment = LineSegment(
            rd.point(rd.key(data, "start", path), f"{path}.start"),
            rd.point(rd.key(data, "end", path), f"{path}.end"),
        )
        if seg.length_m <= 0.0:
            raise rd.fail(path, "a line segment has zero length")
        return seg
    if kind == "arc":
        radius = rd.number(rd.key(data, "radius", path), f"{path}.radius")
        if radius <= 0.0:
            raise rd.fail(f"{path}.radius", "must be positive")
        return ArcSegment(
            rd.point(rd.key(data, "center", path), f"{path}.center"),
            radius,
            rd.number(rd.key(data, "start_angle", path), f"{path}.start_angle"),
            rd.number(rd.key(data, "sweep", path), f"{path}.sweep"),
        )
    return TurnInPlace(
        rd.point(rd.key(data, "at", path), f"{path}.at"),
        rd.number(rd.key(data, "start_heading", path), f"{path}.start_heading"),
        rd.number(rd.key(data, "sweep", path), f"{path}.sweep"),
    )


def _seg_end(seg: Segment) -> tuple[float, float]:
    p = seg.point_at(seg.length_m)[0]
    return (float(p[0]), float(p[1]))


def _seg_start(seg: Segment) -> tuple[float, float]:
    p = seg.point_at(0.0)[0]
    return (float(p[0]), float(p[1]))


#: Samples and mission start/goal must lie this close to the segments' geometry (m).
_ON_PATH_TOL_M = 0.01


def _check_samples_on_path(
    rd: _Reader, segments: tuple[Segment, ...], samples: NDArray[np.float64], mission: Mission
) -> None:
    """The samples, the start and the goal must lie on the segments (a hand-edited file may not)."""
    from scipy.spatial import cKDTree

    pieces = [
        g.point_at(np.linspace(0.0, g.length_m, max(2, math.ceil(g.length_m / 0.004) + 1))) for g in segments
    ]
    tree = cKDTree(np.concatenate(pieces))
    start, goal = _seg_start(segments[0]), _seg_end(segments[-1])
    for name, pose, end in (("start", mission.start, start), ("goal", mission.goal, goal)):
        if math.hypot(pose.x_m - end[0], pose.y_m - end[1]) > _ON_PATH_TOL_M:
            raise rd.fail(
                "segments", f"the path does not {name} at the mission's {name} ({pose.x_m}, {pose.y_m})"
            )
    dist, _ = tree.query(samples[:, 1:3])
    bad = int(np.argmax(dist))
    if dist[bad] > _ON_PATH_TOL_M:
        raise rd.fail(
            f"samples[{bad}]",
            f"({samples[bad, 1]}, {samples[bad, 2]}) is {dist[bad]:.3f} m off the path segments",
        )


def plan_from_dict(data: Any, source: str) -> PlanFile:
    """Validate parsed plan JSON and build the PlanFile; errors name ``source`` and the field."""
    rd = _Reader(source)
    top = rd.mapping(data, "")
    fmt = rd.key(top, "format", "")
    if fmt != PLAN_FORMAT:
        raise rd.fail("format", f"expected {PLAN_FORMAT!r}, got {fmt!r}")
    try:
        mission = mission_from_dict(rd.key(top, "mission", ""), f"{source}: mission")
    except InputError as error:
        raise InputError(str(error)) from None
    segments_raw = rd.sequence(rd.key(top, "segments", ""), "segments")
    if not segments_raw:
        raise rd.fail("segments", "is empty")
    segments = tuple(_segment_from_dict(rd, s, f"segments[{i}]") for i, s in enumerate(segments_raw))
    for i in range(1, len(segments)):
        a, b = _seg_end(segments[i - 1]), _seg_start(segments[i])
        if math.hypot(a[0] - b[0], a[1] - b[1]) > _JOIN_TOL_M:
            raise rd.fail(f"segments[{i}]", f"does not start where segments[{i - 1}] ends")
    samples_raw = rd.sequence(rd.key(top, "samples", ""), "samples")
    if len(samples_raw) < 2:
        raise rd.fail("samples", "needs at least two samples")
    rows = []
    for i, row in enumerate(samples_raw):
        if not isinstance(row, list) or len(row) != 5:
            raise rd.fail(f"samples[{i}]", "expected [t, x, y, heading, v]")
        rows.append([rd.number(x, f"samples[{i}][{j}]") for j, x in enumerate(row)])
    samples = np.array(rows, dtype=float)
    gaps = np.diff(samples[:, 0])
    if np.any(gaps <= 0.0):
        raise rd.fail(f"samples[{int(np.argmax(gaps <= 0.0)) + 1}]", "time does not increase")
    if np.any(gaps > MAX_SAMPLE_GAP_S + 1e-5):
        raise rd.fail(
            f"samples[{int(np.argmax(gaps > MAX_SAMPLE_GAP_S + 1e-5)) + 1}]",
            "more than 0.05 s after the previous",
        )
    if samples[0, 0] != 0.0 or samples[0, 4] != 0.0 or samples[-1, 4] != 0.0:
        raise rd.fail("samples", "must start at t = 0 at rest and end at rest")
    if np.any(samples[:, 4] < 0.0) or np.any(samples[:, 4] > mission.robot.max_speed_mps + 1e-6):
        raise rd.fail("samples", "a speed is negative or above the robot's max_speed")
    _check_samples_on_path(rd, segments, samples, mission)
    certificate = rd.mapping(rd.key(top, "certificate", ""), "certificate")
    if certificate.get("ok") is not True:
        raise rd.fail("certificate.ok", "the plan is not certified: it must not be executed; plan again")
    if "safety" in top:
        safety = SafetyModel.from_dict(top["safety"], f"{source}: safety")
        if abs(safety.decel_mps2 - mission.robot.decel_mps2) > 1e-6:
            raise rd.fail("safety.decel_mps2", "differs from the mission robot's decel")
    else:
        safety = SafetyModel.paper(mission.robot)
    route_raw = rd.sequence(rd.key(top, "route", ""), "route")
    route = tuple(rd.point(p, f"route[{i}]") for i, p in enumerate(route_raw))
    travel_time = rd.number(rd.key(top, "travel_time", ""), "travel_time")
    if abs(travel_time - samples[-1, 0]) > 1e-4:
        raise rd.fail(
            "travel_time", f"{travel_time} s does not match the last sample's t = {samples[-1, 0]} s"
        )
    return PlanFile(
        mission=mission,
        segments=segments,
        samples=samples,
        travel_time_s=travel_time,
        length_m=rd.number(rd.key(top, "length", ""), "length"),
        max_speed_mps=rd.number(rd.key(top, "max_speed", ""), "max_speed"),
        mean_speed_mps=rd.number(rd.key(top, "mean_speed", ""), "mean_speed"),
        route=route,
        certificate=certificate,
        raw=top,
        source=source,
        safety=safety,
    )


def plan_file_of(plan: Plan, source: str) -> PlanFile:
    """A fresh plan in its hand-off form: exactly what writing and loading its plan file would give."""
    return plan_from_dict(plan_to_dict(plan), source)


def load_plan(path: str | os.PathLike[str]) -> PlanFile:
    """Read and validate a plan file; raises InputError (one line, naming file and field) on any problem."""
    source = os.fspath(path)
    text = read_text(source, "plan file", max_bytes=MAX_PLAN_BYTES)
    data = parse_json(text, source, "plan file")  # size, depth and number limits first (files.py)
    try:
        return plan_from_dict(data, source)
    except (OverflowError, RecursionError, ValueError) as error:  # e.g. a 400-digit number in a float field
        raise InputError(f"{source}: not a valid plan file: {' '.join(str(error).split())}") from None


def is_plan_file(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` looks like a plan file (JSON with the plan format), for `create-vc run`."""
    p = Path(os.fspath(path))
    if p.suffix.lower() == ".json":
        return True
    try:
        with open(p, encoding="utf-8") as stream:
            head = stream.read(4096)
    except (OSError, UnicodeDecodeError):
        return False
    return PLAN_FORMAT in head and head.lstrip().startswith("{")
