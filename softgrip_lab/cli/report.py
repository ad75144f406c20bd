"""``sglab report``: rebuild a run's tables, figures and report.pdf from its files."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("report")
@click.argument("run_dir", type=click.Path(file_okay=False, exists=True, path_type=Path))
def command(run_dir: Path) -> None:
    """Rebuild a run's tables, figures and report.pdf from what it wrote (finished or not)."""
    from softgrip_lab.report import write_reports
    from softgrip_lab.report.rebuild import rebuild_reports

    notes = rebuild_reports(run_dir) + write_reports(run_dir)
    for line in dict.fromkeys(notes):
        click.echo(f"report: {line}", err=True)
    click.echo(str(run_dir))
