"""``sglab identify``: each finger's ARX model and threshold from a run -> calibration.yaml."""

from __future__ import annotations

from pathlib import Path

import click

from softgrip_lab.cli.common import FILE
from softgrip_lab.core.errors import ConfigError


@click.command("identify")
@click.argument("run_dir", type=click.Path(file_okay=False, exists=True, path_type=Path))
@click.option(
    "--out",
    type=FILE,
    default=None,
    help="Calibration file to write or update (default: RUN_DIR/calibration.yaml).",
)
@click.option(
    "--percentile",
    type=click.FloatRange(50, 100),
    default=80.0,
    show_default=True,
    help="Percentile of |e_t| in free triangle tracking that becomes e_tr.",
)
@click.option(
    "--dead-zone",
    type=float,
    default=None,
    help="Valve dead zone (%%) removed from the duty; default: the run's rig d_bias.",
)
def command(run_dir: Path, out: Path | None, percentile: float, dead_zone: float | None) -> None:
    """Fit each finger's ARX model (prbs runs) and threshold (triangle runs) -> calibration.yaml."""
    from softgrip_lab.report.design_summary import identification_lines
    from softgrip_lab.report.identification import identify_run, write_calibration

    out = out or run_dir / "calibration.yaml"
    try:
        result = identify_run(run_dir, percentile, dead_zone=dead_zone)
        write_calibration(result, out)
    except ValueError as exc:  # the fit refuses data it cannot use: the run given is at fault
        raise ConfigError(str(exc)) from exc
    for line in identification_lines(result):
        click.echo(line, err=True)
    click.echo(str(out))
