"""``simxr-bench report``: a thin shell over :mod:`simxr_bench.report`."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("report")
@click.argument("sources", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path), help="Report folder.")
def report_command(sources, out) -> None:
    """The paper's tables and plots from saved evaluations (no re-evaluation).

    SOURCES: simxr-eval files (eval simxr --out), run folders holding them, and
    simxr-imitation files (eval imitator --out), all of one rig. Writes report.md,
    a self-contained report.html, one CSV per table and the plots, with the paper's
    published numbers beside each table.

    \b
    Example:
      simxr-bench report runs/simxr runs/novis teacher.json --out report/
    """
    from ..report.tables import load_results
    from ..report.write import write_report

    page = write_report(load_results(list(sources)), out)
    click.echo(f"wrote {page} (and report.md, the tables' CSVs, the plots) in {out}")
