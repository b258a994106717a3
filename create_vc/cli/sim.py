"""`create-vc sim`: serve a simulated Create on a pseudo-terminal in real time until interrupted.

The first stdout line is the device path, alone; on SIGINT/SIGTERM one summary line follows. Stderr
says which robot is served (model, baud, mission), and create_vc.cli.sim_registry records it so a client
that gets no answer on this pty is told about a model or baud mismatch directly.
Every createsim:// URL parameter is available through ``--set key=value`` (see create_vc.sim.config).
"""

from __future__ import annotations

from typing import Literal

import typer

from create_vc.cli.app import app
from create_vc.cli.sim_registry import SimRecord, remove_record, write_record
from create_vc.errors import InputError


def served_record(simulator: object, device: str, mission: str | None) -> SimRecord:
    """What a `create-vc sim` process serves: the simulator's model and power-on baud, the mission."""
    import os

    from firmware_protocol.robot_spec import robot_spec

    model = simulator.model  # type: ignore[attr-defined]
    baud = simulator.config.baud or robot_spec(model).default_baud  # type: ignore[attr-defined]
    return SimRecord(device=device, model=model.value, baud=int(baud), mission=mission, pid=os.getpid())


def describe(record: SimRecord, path: str) -> str:
    """The stderr line: which robot is on the pty and what a client must set to talk to it."""
    where = f"the mission {record.mission}" if record.mission else "an empty world"
    return (
        f"serving a simulated {record.model} at {record.baud} baud on {path}, in {where}; "
        f"connect with --port {path} --model {record.model}"
        + ("" if record.baud == _default_baud(record.model) else f" --baud {record.baud}")
        + "; Ctrl-C stops it"
    )


def _default_baud(model: str) -> int:
    from firmware_protocol.robot_spec import robot_spec

    return robot_spec(model).default_baud


@app.command()
def sim(
    model: Literal["create1", "create2"] | None = typer.Option(
        None, "--model", help="Robot model (default: the mission's, else create2)."
    ),
    mission: str | None = typer.Option(
        None, "--mission", metavar="MISSION", help="Mission YAML: walls, obstacles, start."
    ),
    seed: int = typer.Option(0, "--seed", metavar="N", help="Seed of the simulator's random generator."),
    start: str | None = typer.Option(
        None, "--start", metavar="X,Y[,DEG]", help="Start pose in m, heading in degrees."
    ),
    box: list[str] | None = typer.Option(  # noqa: B008
        None, "--box", metavar="X0,Y0,X1,Y1", help="An obstacle the mission does not know, in m (repeatable)."
    ),
    link: str | None = typer.Option(
        None, "--link", metavar="PATH", help="Also make this symlink to the device."
    ),
    settings: list[str] | None = typer.Option(  # noqa: B008
        None,
        "--set",
        metavar="KEY=VALUE",
        help="Any createsim:// URL parameter, e.g. --set slip=0.01 (repeatable).",
    ),
) -> None:
    """Serve a simulated robot on a pty; print its path, run until Ctrl-C, print a summary."""
    import dataclasses
    import signal
    import sys
    from urllib.parse import urlencode

    from create_vc.sim.clock import RealtimeClock
    from create_vc.sim.config import SimConfig
    from create_vc.sim.pty_server import PtyServer
    from create_vc.sim.simulator import build_simulator

    pairs: list[tuple[str, str]] = []
    for key, value in (("model", model), ("mission", mission), ("start", start)):
        if value is not None:
            pairs.append((key, value))
    pairs.append(("seed", str(seed)))
    pairs += [("box", b) for b in box or []]
    for setting in settings or []:
        key, sep, value = setting.partition("=")
        if not sep:
            raise InputError(f"--set {setting!r}: expected key=value, e.g. --set slip=0.01")
        pairs.append((key, value))
    try:
        config = SimConfig.from_query(urlencode(pairs))
    except ValueError as error:
        raise InputError(str(error).replace("createsim URL parameter", "sim option")) from None
    if config.clock != "realtime":
        config = dataclasses.replace(config, clock="realtime")
    try:
        simulator = build_simulator(config, RealtimeClock())
    except (OSError, ValueError) as error:
        raise InputError(f"sim: {error}") from None
    simulator.record_trace = False  # runs for hours: keep no per-tick history
    try:
        server = PtyServer(simulator, link)
    except OSError as error:
        from create_vc.errors import DeviceError

        raise DeviceError(f"sim: cannot create a pseudo-terminal ({error})") from None

    stop = {"flag": False}

    def _stop(signum: int, frame: object) -> None:
        stop["flag"] = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    record = served_record(simulator, server.device_path, config.mission)
    record_file = write_record(record)
    print(server.path, flush=True)
    print(f"create-vc sim: {describe(record, server.path)}", file=sys.stderr, flush=True)
    try:
        server.serve(lambda: stop["flag"])
    finally:
        server.close()
        remove_record(record_file)
        print(server.summary(), flush=True)
        sys.stdout.flush()
