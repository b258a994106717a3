"""`create-vc sim`: serve a simulated Create on a pseudo-terminal in real time until interrupted.

The first stdout line is the device path, alone; on SIGINT/SIGTERM one summary line follows.
Every createsim:// URL parameter is available through ``--set key=value`` (see create_vc.sim.config).
"""

from __future__ import annotations

import typer

from create_vc.cli.app import app
from create_vc.errors import InputError


@app.command()
def sim(
    model: str | None = typer.Option(
        None, "--model", help="create1 | create2 (default: the mission's, else create2)."
    ),
    mission: str | None = typer.Option(None, "--mission", help="Mission YAML: walls, obstacles, start."),
    seed: int = typer.Option(0, "--seed", help="Seed of the simulator's random generator."),
    start: str | None = typer.Option(None, "--start", help="Start pose x,y[,heading_deg]."),
    box: list[str] | None = typer.Option(None, "--box", help="Unmapped box x0,y0,x1,y1 (repeatable)."),  # noqa: B008
    link: str | None = typer.Option(None, "--link", help="Also make this symlink to the device."),
    settings: list[str] | None = typer.Option(  # noqa: B008
        None, "--set", help="Any createsim:// URL parameter as key=value, e.g. --set slip=0.01 (repeatable)."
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
    print(server.path, flush=True)
    try:
        server.serve(lambda: stop["flag"])
    finally:
        server.close()
        print(server.summary(), flush=True)
        sys.stdout.flush()
