"""``sglab twin fit``: fit the twin's contact and friction parameters to a lab's own runs."""

from __future__ import annotations

from pathlib import Path

import click

from softgrip_lab.cli.common import FILE, executor_options


@click.group("twin")
def command() -> None:
    """The simulated rig (digital twin) of a lab's own gripper."""


@command.command("fit")
@click.argument(
    "run_dirs",
    nargs=-1,
    required=True,
    metavar="RUN_DIR...",
    type=click.Path(file_okay=False, exists=True, path_type=Path),
)
@click.option(
    "--params",
    "names",
    required=True,
    metavar="NAME,...",
    help="Twin parameters to fit, comma-separated rig-file paths: "
    "sim.fingers.F1.bending_stiffness_Nmm_per_deg,sim.finger_object_mu_kinetic,...",
)
@click.option(
    "--rig",
    type=FILE,
    default=None,
    help="Rig whose twin to start from (default: the first run's rig file, else the built-in).",
)
@click.option(
    "--out",
    type=FILE,
    default=None,
    help="Fitted rig file to write (default: RUN_DIR/fitted.yaml); its table goes beside it.",
)
@executor_options("Twin trials in parallel processes.")
def fit(
    run_dirs: tuple[Path, ...],
    names: str,
    rig: Path | None,
    out: Path | None,
    workers: int,
    executor: str,
    scheduler: str | None,
) -> None:
    """Re-run each run's trials on the twin and fit the named parameters to the recorded
    measures; write a rig file with the fitted sim: section and a table (exit 2 when the data
    cannot determine a parameter)."""
    from softgrip_lab.fit.session import FitOptions, fit_runs

    options = FitOptions(workers, executor, scheduler)
    done = fit_runs(run_dirs, [n for n in names.split(",") if n.strip()], rig, out, options)
    r = done.result
    for p, before, after, sd in zip(r.params, r.before, r.after, r.sd):
        unit = "" if p.unit == "1" else f" {p.unit}"
        click.echo(f"{p.path}: {before:.6g} -> {after:.6g} +/- {sd:.2g}{unit}", err=True)
    for m in r.measures:
        click.echo(
            f"{m.run} {m.measure}: RMS residual {m.rms_before:.4g} -> {m.rms_after:.4g}", err=True
        )
    click.echo(f"table: {done.table}", err=True)
    click.echo(str(done.rig))
