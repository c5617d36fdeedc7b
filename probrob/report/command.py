"""``probrob report RESULTS.json [-o report.html]``: the interactive page from a document."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import click


@click.command("report", short_help="Rebuild report.html from a results document.")
@click.argument("results", type=click.Path(dir_okay=False))
@click.option("--output", "-o", type=click.Path(dir_okay=False), default=None,
              help="Where to write the page (default: report.html beside RESULTS).")
def report_cmd(results: str, output: str | None) -> None:
    """Write the self-contained interactive page (table, figures, belief viewers, the world
    in 3-D) of the results document RESULTS, from the document alone."""
    from probrob.experiments.results import read_json
    from probrob.report import write_report_html

    path = Path(results)
    if not path.is_file():
        raise FileNotFoundError(f"results: no such file {results}")
    out = write_report_html(read_json(path), output or path.with_name("report.html"))
    size = out.stat().st_size / 1e6
    click.echo(f"wrote {out} ({size:.1f} MB)")


def register(group: click.Group, wrap: Callable[[Callable], Callable]) -> None:
    """Add ``report`` to the ``probrob`` group, its callback wrapped by ``wrap`` (the CLI's
    one-line errors)."""
    report_cmd.callback = wrap(report_cmd.callback)
    group.add_command(report_cmd)
