"""``sglab design``: each finger's loops checked with its own model, with figures."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from softgrip_lab.cli.common import FILE, rig_file
from softgrip_lab.core.errors import ConfigError, TrialFailed


@click.command("design")
@click.option("--rig", type=FILE, default=None, help="Rig file (default: the built-in twin).")
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Folder for the figures (default: reports/design/<rig file>-<path hash>/).",
)
def command(rig: Path | None, out: Path | None) -> None:
    """Check each finger's loops with its own model: poles, zeros, stable gain ranges, figures.

    Exit 1 when a loop is unstable.
    """
    from softgrip_lab.preflight.design_gate import design_checks
    from softgrip_lab.report.design_summary import design_figures, design_folder, design_lines

    rig_ = rig_file(rig)
    folder = out or design_folder(rig)
    if folder.exists() and not folder.is_dir():  # before any line is printed or file written
        raise ConfigError(f"--out {folder}: exists and is not a folder; choose another --out")
    checks = design_checks(rig_)
    for line in design_lines(rig_, checks):
        click.echo(line)
    label = f"{rig_.name} ({rig})" if rig is not None else None
    try:
        written = design_figures(rig_, folder, label)
    except OSError as exc:  # a full disk or a read-only folder: not the input's fault
        click.echo(
            f"sglab: --out {folder}: cannot write the figures: {exc.strerror or exc}", err=True
        )
        sys.exit(TrialFailed.exit_code)
    for path in written:
        click.echo(f"wrote {path}", err=True)
    click.echo(str(folder))
    sys.exit(0 if all(c.ok for c in checks.values()) else TrialFailed.exit_code)
