"""Ground truth of a compiled script, checked without the compiler's own code.

A script is uploaded to a simulated Create 1 (createsim://, lockstep clock: simulated time advances
only while the test waits) and played with no host byte; the simulator's true pose trace is then
measured against the mission's world with shapely directly (not create_vc's Workspace): exact
clearance of the robot's disc, the braking margin c(q) − d(v) from the true ground speed, and the final
goal error. The firmware model inside the compiler (``predict``) is never consulted here.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import serial
import shapely
import yaml
from numpy.typing import NDArray
from shapely.geometry import Polygon

import create_vc  # noqa: F401  (registers the createsim:// handler)
from create_vc.mission import Mission, mission_to_dict
from create_vc.script.compiler import CompiledScript
from create_vc.script.upload import upload_script

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Run:
    """A played script's true trace (one row per 15 ms tick from Play on) and its measures."""

    time_s: FloatArray
    xy: FloatArray  # true centre positions
    heading_rad: FloatArray
    speed_mps: FloatArray  # true forward speed over ground
    in_contact: bool
    bytes_in_while_playing: int

    @property
    def end(self) -> tuple[float, float, float]:
        return float(self.xy[-1, 0]), float(self.xy[-1, 1]), float(self.heading_rad[-1])

    def goal_error_m(self, mission: Mission) -> float:
        return math.hypot(self.xy[-1, 0] - mission.goal.x_m, self.xy[-1, 1] - mission.goal.y_m)

    def moving_s(self) -> float:
        """From Play to the last tick with the body moving."""
        moving = np.nonzero(np.abs(self.speed_mps) > 0.0)[0]
        return float(self.time_s[moving[-1]] - self.time_s[0]) if moving.size else 0.0


def free_space(mission: Mission) -> Polygon:
    """The mission's free space (boundary minus obstacles) as a shapely polygon, built here."""
    area = Polygon(mission.world.boundary)
    for obstacle in mission.world.obstacles:
        area = area.difference(Polygon(obstacle))
    return area


def exact_clearance(mission: Mission, xy: FloatArray, inflation_m: float | None = None) -> FloatArray:
    """Signed distance from each centre to the free space's edge, less the robot's radius and margin.

    Negative means the disc overlaps a wall or an obstacle. ``inflation_m`` defaults to the robot's
    radius plus safety margin (what the braking constraint is about); pass the radius alone to ask
    whether the disc touches anything.
    """
    area = free_space(mission)
    edge = area.boundary
    points = shapely.points(xy)
    distance = shapely.distance(edge, points)
    inside = shapely.intersects(area, points)
    signed = np.where(inside, distance, -distance)
    robot = mission.robot
    inflate = robot.radius_m + robot.safety_margin_m if inflation_m is None else inflation_m
    return np.asarray(signed - inflate, dtype=float)


def braking_margins(mission: Mission, run: Run) -> FloatArray:
    """c(q) − d(v) at every tick and at the middle of every tick's chord (with the larger speed).

    d(v) = v·t_r + v²/(2·decel), written out here from the method's definition.
    """
    robot = mission.robot
    v = np.abs(run.speed_mps)
    d = v * robot.reaction_time_s + v**2 / (2.0 * robot.decel_mps2)
    at_ticks = exact_clearance(mission, run.xy) - d
    mid = 0.5 * (run.xy[1:] + run.xy[:-1])
    between = exact_clearance(mission, mid) - np.maximum(d[1:], d[:-1])
    return np.concatenate((at_ticks, between))


def mission_file(mission: Mission, folder: Path) -> Path:
    """The mission written as YAML (the simulator reads its world from a file)."""
    path = folder / f"{mission.name or 'mission'}.yaml"
    path.write_text(yaml.safe_dump(mission_to_dict(mission)), encoding="utf-8")
    return path


#: The simulated motors the script tests compile for (their SIM_FIRMWARE), not the spec default.
SIM_MOTOR_ACCEL_MPS2 = 1.5


def play(
    script: CompiledScript, mission_path: Path | str | None = None, extra: str = "", slack_s: float = 2.0
) -> Run:
    """Upload and play ``script`` on a lockstep createsim:// Create 1 at its start pose; the true trace.

    ``mission_path`` is the world the simulator uses (default: the script's mission, written to a
    temporary file); ``extra`` adds URL parameters (e.g. ``&accel=1.0`` for the motors' rate). The motors
    run at ``SIM_MOTOR_ACCEL_MPS2`` (the rate these tests compile for) unless ``extra`` names another.
    """
    if "accel=" not in extra:
        extra += f"&accel={SIM_MOTOR_ACCEL_MPS2!r}"
    with tempfile.TemporaryDirectory() as folder:
        path = mission_path if mission_path is not None else mission_file(script.mission, Path(folder))
        x, y, h = script.start_pose
        url = f"createsim://?model=create1&mission={path}&seed=1&start={x!r},{y!r},{math.degrees(h)!r}{extra}"
        port = serial.serial_for_url(url, baudrate=57600, timeout=0.1)
        try:
            sim = port.sim
            upload_script(port, script.body, play=True)
            started = sim.truth.time_s
            received = sim.stats.bytes_in
            # Sleep on the simulated clock well past any plausible end: no reads, no writes meanwhile.
            port.clock.sleep(1.5 * script.predicted.duration_s + slack_s)
            quiet = sim.stats.bytes_in - received
            trace = [row for row in sim.trace if row.time_s >= started]
        finally:
            port.close()
    return Run(
        time_s=np.array([row.time_s for row in trace]),
        xy=np.array([(row.x_m, row.y_m) for row in trace]),
        heading_rad=np.array([row.heading_rad for row in trace]),
        speed_mps=np.array([row.speed_mps for row in trace]),
        in_contact=any(row.in_contact for row in trace),
        bytes_in_while_playing=quiet,
    )
