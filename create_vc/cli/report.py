"""`create-vc report`: summary figures of a run log, and a plot of planned against executed (along s)."""

from __future__ import annotations

import typer

from create_vc.cli.app import app


@app.command()
def report(
    log: str = typer.Argument(
        ..., metavar="RUN.jsonl", help="Run log (.jsonl) written by create-vc run --log."
    ),
    plot: str | None = typer.Option(
        None, "--plot", metavar="REPORT.png", help="Write the report figure (PNG, PDF or SVG) here."
    ),
) -> None:
    """Summarise a run log (time, errors, braking margin); --plot draws planned against executed along s."""
    from create_vc.executive.report import format_summary, load_run, plot_run

    run_data = load_run(log)
    typer.echo(format_summary(run_data))
    if plot is not None:
        plot_run(run_data, plot)
        typer.echo(f"wrote {plot}")
