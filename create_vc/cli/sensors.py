"""`create-vc sensors`: connect to a robot (or the simulator) and show every sensor of its model.

One-shot by default (one read of group 6 on Create 1, group 100 on Create 2); ``--watch`` streams the
same group and refreshes the table live until Ctrl-C. The robot is left stopped in Passive either way.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Literal

import typer

from create_vc.cli.app import app
from create_vc.cli.signals import StopSignals, active, stops_on_signals
from create_vc.errors import InputError

if TYPE_CHECKING:
    from rich.table import Table

    from create_vc.driver import Create, StreamStats


def _sim_url(model: str, realtime: bool) -> str:
    return f"createsim://?model={model}" + ("&clock=realtime" if realtime else "")


def sensor_table(
    model: str, values: Mapping[int, int], title: str, stats: StreamStats | None = None, mode_offset: int = 0
) -> Table:
    """Every single packet of ``model``: id, name, value with its unit, and the raw number.

    ``mode_offset`` is the driver's correction for firmware that reports packet 35 one too high.
    """
    from rich.table import Table

    from firmware_protocol import format_value, packet_table

    table = Table(title=title, caption=_stats_caption(stats) if stats is not None else None)
    table.add_column("id", justify="right")
    table.add_column("sensor")
    table.add_column("value")
    table.add_column("raw", justify="right")
    for pid, spec in packet_table(model).items():
        if pid == 35 and pid in values and mode_offset and values[pid] > 0:
            shown = format_value(model, pid, values[pid] - mode_offset) + f" (firmware reports {values[pid]})"
            table.add_row(str(pid), spec.name, shown, str(values[pid]))
        elif pid in values:
            table.add_row(str(pid), spec.name, format_value(model, pid, values[pid]), str(values[pid]))
        else:
            table.add_row(str(pid), spec.name, "-", "-")
    return table


def _stats_caption(stats: StreamStats) -> str:
    return f"frames {stats.frames}, corrupt {stats.corrupt_frames}, bytes skipped {stats.bytes_skipped}"


def _watch(robot: Create, title: str, max_frames: int | None, signals: StopSignals | None) -> None:
    """Stream and redraw until ``max_frames`` or a stop signal, polled once per frame (never raised inside
    driver I/O or a redraw, so an early Ctrl-C cannot leave a half-closed session behind)."""
    from rich.live import Live

    from create_vc.driver import ALL_SENSORS_GROUP

    def stopping() -> bool:
        return signals is not None and signals.poll() is not None

    # Even after an early signal the first frame is read and shown (one table, ~50 ms): the watch ends
    # the same way whenever the signal comes.
    group = ALL_SENSORS_GROUP[robot.model]
    # At a slow rate the whole group does not fit the 15 ms budget: the baud's own stream set instead.
    robot.start_stream([group] if robot.fits_stream([group]) else list(robot.default_stream_ids))
    frame = robot.read_frame()
    shown_at = frame.time_s
    count = 1
    first = sensor_table(robot.model.value, frame.values, title, robot.stream_stats, robot.mode_offset)
    with Live(first, auto_refresh=False) as live:
        try:
            while (max_frames is None or count < max_frames) and not stopping():
                frame = robot.read_frame()
                count += 1
                if frame.time_s - shown_at >= 0.1 or count == max_frames:  # redraw at ~10 Hz
                    stats, offset = robot.stream_stats, robot.mode_offset
                    live.update(sensor_table(robot.model.value, frame.values, title, stats, offset))
                    live.refresh()
                    shown_at = frame.time_s
        except KeyboardInterrupt:
            pass  # Ctrl-C ends the watch normally; the with-block of the caller stops the robot


def _warn(message: str) -> None:
    typer.echo(f"create-vc: warning: {message}", err=True)


@app.command()
@stops_on_signals(exit_code=0, raising=False, what="the robot was stopped and left in Passive")
def sensors(
    port: str | None = typer.Option(
        None, "--port", metavar="DEVICE", help="Serial device or pyserial URL of the robot."
    ),
    sim: bool = typer.Option(False, "--sim", help="Use the simulated robot (createsim://)."),
    model: Literal["create1", "create2"] = typer.Option("create2", "--model", help="Robot model."),
    baud: int | None = typer.Option(None, "--baud", help="Serial rate (default: the model's)."),
    watch: bool = typer.Option(False, "--watch", help="Refresh the table live from the stream until Ctrl-C."),
    no_wake: bool = typer.Option(False, "--no-wake", help="Send no BRC wake pulse (RTS/DTR) on connect."),
    max_frames: int | None = typer.Option(None, "--max-frames", hidden=True),
) -> None:
    """Connect and show every sensor of the model once (or live with --watch), with names and units."""
    from rich.console import Console

    from create_vc.driver import Create

    if (port is None) == (not sim):
        raise InputError("sensors: give exactly one of --port DEVICE or --sim")
    if model not in ("create1", "create2"):
        raise InputError(f"sensors: --model must be create1 or create2, got {model!r}")
    target = port if port is not None else _sim_url(model, realtime=watch)
    title = f"{model} sensors on {'the simulator' if sim else port}"
    with Create(target, model=model, baud=baud, wake=not no_wake, warn=_warn) as robot:
        if watch:
            _watch(robot, title, max_frames, active())
        else:
            values = robot.read_all()
            Console().print(sensor_table(model, values, title, mode_offset=robot.mode_offset))
