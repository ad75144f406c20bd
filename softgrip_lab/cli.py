"""The ``sglab`` command line: run, validate, steps, schema, report."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any, NoReturn

import click

from softgrip_lab import __version__
from softgrip_lab.cli_guard import GuardedGroup
from softgrip_lab.engine import interrupts
from softgrip_lab.errors import (
    ConfigError,
    RunInterrupted,
    SglabError,
    ValidationFailed,
    VentFailed,
)

EXIT_FAILED, EXIT_INVALID, EXIT_VENT, EXIT_INTERRUPTED = 1, 2, 3, 130
SEED = click.IntRange(0, 2**64 - 1)
"""A run seed: what numpy's SeedSequence takes, refused by click before anything is made."""


def _fail(message: str, code: int) -> NoReturn:
    click.echo(f"sglab: {message}", err=True)
    sys.exit(code)


@click.group(cls=GuardedGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="sglab")
def cli() -> None:
    """Run declarative experiment protocols on a two-finger soft gripper (or its twin)."""


@cli.command()
@click.argument("protocol", type=click.Path(dir_okay=False, path_type=Path), required=False)
@click.option("--rig", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Rig file (default: rigs/sim.yaml beside the protocol, else the built-in twin).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Run directory (default: reports/<protocol name>/<UTC timestamp>/).")
@click.option("--seed", type=SEED, default=None,
              help="Run seed; trial seeds derive from it [default: 0].")
@click.option("--set", "sets", multiple=True, metavar="NAME=VALUE",
              help="Override a parameter's default; a swept parameter is pinned to the value.")
@click.option("--workers", type=click.IntRange(1, 1024), default=1, show_default=True,
              help="Trials in parallel processes (simulated rigs only).")
@click.option("--executor", type=click.Choice(["local", "dask"]), default="local",
              show_default=True, help="local processes, or a Dask distributed cluster ([dask] extra).")
@click.option("--scheduler", metavar="ADDRESS", default=None,
              help="Dask scheduler address (default: a LocalCluster of --workers processes).")
@click.option("--resume", "resume", type=click.Path(file_okay=False, path_type=Path), default=None,
              metavar="RUN_DIR", help="Continue an unfinished run from its first unfinished trial.")
@click.option("--retry-failed", is_flag=True,
              help="With --resume: also redo the trials lost to the infrastructure (a worker "
                   "that died, a full disk); --resume lists them.")
@click.option("--fault", "faults", multiple=True, metavar="SPEC",
              help="Inject a fault (simulated or emulated devices), e.g. loadcell:status_fault@2.5 "
                   "or valves:disconnect@1.0,trials=3; docs/reliability.md.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar and no stats table.")
@click.option("--no-report", is_flag=True, help="Skip stats.csv, fits.csv, figures/ and report.pdf.")
@click.option("--record-video", is_flag=True,
              help="Simulated rig: render the fingers and record trials/NNN/camera.avi "
                   "(the vision pipeline then measures the bending in the loop).")
def run(protocol: Path | None, rig: Path | None, out: Path | None, seed: int | None,
        sets: tuple[str, ...], workers: int, executor: str, scheduler: str | None,
        resume: Path | None, retry_failed: bool, faults: tuple[str, ...], quiet: bool,
        no_report: bool, record_video: bool) -> None:
    """Run PROTOCOL (or --resume RUN_DIR); prints the run directory as the last line.

    Exit 1 if any trial failed, 2 for invalid input, 3 if venting failed, 130 if interrupted.
    """
    from softgrip_lab.cli_run import RunRequest, run_command

    request = RunRequest(protocol, rig, out, seed, sets, workers, executor, scheduler, resume,
                         record_video, faults, retry_failed)
    interrupts.install()  # main() did it first; again for in-process callers (CliRunner)
    try:
        run_dir, status = run_command(request, quiet, not no_report)
    except ValidationFailed as exc:
        click.echo(str(exc), err=True)
        sys.exit(EXIT_INVALID)
    except ConfigError as exc:
        _fail(str(exc), EXIT_INVALID)
    except VentFailed as exc:
        _fail(f"DANGER: {exc}. The fingers may still be pressurised: close the air supply.", EXIT_VENT)
    except RunInterrupted as exc:
        click.echo(f"sglab: run aborted: {exc}; valves vented", err=True)
        if exc.run_dir is not None:
            click.echo(str(exc.run_dir))
        sys.exit(EXIT_INTERRUPTED)
    except SglabError as exc:
        _fail(str(exc), EXIT_FAILED)
    click.echo(str(run_dir))
    sys.exit(0 if status == "completed" else EXIT_FAILED)


@cli.command()
@click.argument("protocol", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--rig", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Rig file whose timing, gains and thresholds the rehearsal uses.")
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the rehearsal.")
@click.option("--set", "sets", multiple=True, metavar="NAME=VALUE", help="Override a parameter.")
@click.option("--draws", type=click.IntRange(1, 1000), default=1, show_default=True,
              help="vary: draws rehearsed per sweep point, spread over the samples.")
def plan(protocol: Path, rig: Path | None, seed: int, sets: tuple[str, ...], draws: int) -> None:
    """Rehearse PROTOCOL on the rig's twin: timelines, durations, predicted failures.

    Applies the checks of `sglab run` first (exit 2). Touches no hardware. Exit 1 when the twin
    predicts a trial fails.
    """
    from rich.console import Console

    from softgrip_lab.cli_plan import print_plan
    from softgrip_lab.engine.plan import plan_protocol
    from softgrip_lab.engine.rigfile import load_rig
    from softgrip_lab.protocol.loader import load_protocol, parse_overrides

    try:
        loaded = load_protocol(protocol, parse_overrides(sets))
        rig_file, rig_path = load_rig(rig, protocol)
        result = plan_protocol(loaded, rig_file, seed, rig_path, draws)
    except ValidationFailed as exc:
        click.echo(str(exc), err=True)
        sys.exit(EXIT_INVALID)
    except ConfigError as exc:
        _fail(str(exc), EXIT_INVALID)
    console = Console()
    if not console.is_terminal:
        console = Console(width=120)
    print_plan(result, console)
    sys.exit(EXIT_FAILED if result.failures else 0)


@cli.command()
@click.argument("protocols", nargs=-1, required=True, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--rig", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Also validate this rig file.")
def validate(protocols: tuple[Path, ...], rig: Path | None) -> None:
    """Check protocols (and a rig) without running anything. Exit 2 on any problem."""
    from softgrip_lab.engine.limit_gate import checked_protocol
    from softgrip_lab.engine.rigfile import load_rig
    from softgrip_lab.protocol.loader import load_protocol

    bad_rig = rig is not None and _report_problems(str(rig), lambda: load_rig(rig))
    bad = int(bad_rig)

    def check(path: Path) -> None:
        if bad_rig:  # its problems are said once, above, not again for every protocol
            load_protocol(path)
            return
        try:
            rig_file, rig_path = load_rig(rig, path)
        except SglabError:
            load_protocol(path)  # the protocol's own problems first, then the rig's
            raise
        # one pass: schema, sweep points, design, limits and draws, every problem at once
        _, problems, warnings = checked_protocol(path, rig_file, rig_path)
        for warning in warnings:
            click.echo(f"{path}: {warning}", err=True)
        if problems:
            raise ValidationFailed(problems)

    for path in protocols:
        bad += _report_problems(str(path), lambda p=path: check(p))
    click.echo(f"{len(protocols) - min(bad, len(protocols))} of {len(protocols)} protocols valid",
               err=True)
    sys.exit(EXIT_INVALID if bad else 0)


def _rig_or_exit(path: Path | None) -> Any:
    """The rig file at ``path`` (built-in twin when None); exit 2 with its problems if invalid."""
    from softgrip_lab.engine.rigfile import load_rig

    try:
        return load_rig(path)[0]
    except ValidationFailed as exc:
        click.echo(str(exc), err=True)
        sys.exit(EXIT_INVALID)
    except ConfigError as exc:
        _fail(str(exc), EXIT_INVALID)


def _report_problems(path: str, load: Any) -> int:
    """Run a loader; print its problems as PATH:LINE:COL lines. Returns 1 if it failed."""
    try:
        load()
    except ValidationFailed as exc:
        for problem in exc.problems:
            click.echo(str(problem))
        return 1
    except SglabError as exc:
        click.echo(f"{path}:1:1: {exc}")
        return 1
    return 0


@cli.command()
def steps() -> None:
    """List every step kind with its fields, the sample columns, and the device drivers."""
    from softgrip_lab.cli_docs import print_steps

    print_steps()


@cli.command()
def schema() -> None:
    """Print the JSON Schema of the protocol language (for editor completion)."""
    from softgrip_lab.protocol.schema import protocol_json_schema

    click.echo(json.dumps(protocol_json_schema(), indent=2))


@cli.command()
@click.argument("run_dir", type=click.Path(file_okay=False, exists=True, path_type=Path))
def report(run_dir: Path) -> None:
    """Rebuild a run's tables, figures and report.pdf from what it wrote to disk (finished or not)."""
    from softgrip_lab.report import write_reports
    from softgrip_lab.report.rebuild import rebuild_reports

    try:
        notes = rebuild_reports(run_dir) + write_reports(run_dir)
    except SglabError as exc:
        _fail(str(exc), EXIT_INVALID)
    for line in dict.fromkeys(notes):
        click.echo(f"report: {line}", err=True)
    click.echo(str(run_dir))


@cli.command()
@click.argument("run_dir", type=click.Path(file_okay=False, exists=True, path_type=Path))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Calibration file to write or update (default: RUN_DIR/calibration.yaml).")
@click.option("--percentile", type=click.FloatRange(50, 100), default=80.0, show_default=True,
              help="Percentile of |e_t| in free triangle tracking that becomes e_tr.")
@click.option("--dead-zone", type=float, default=None,
              help="Valve dead zone (%%) removed from the duty; default: the run's rig d_bias.")
def identify(run_dir: Path, out: Path | None, percentile: float, dead_zone: float | None) -> None:
    """Fit each finger's ARX model (prbs runs) and threshold (triangle runs) -> calibration.yaml."""
    from softgrip_lab.cli_design import identification_lines
    from softgrip_lab.report.identify import identify_run, write_calibration

    out = out or run_dir / "calibration.yaml"
    try:
        result = identify_run(run_dir, percentile, dead_zone=dead_zone)
        write_calibration(result, out)
    except (SglabError, ValueError) as exc:
        _fail(str(exc), EXIT_INVALID)
    for line in identification_lines(result):
        click.echo(line, err=True)
    click.echo(str(out))


@cli.command()
@click.option("--rig", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Rig file (default: the built-in twin).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Folder for the figures (default: reports/design/<rig file>-<path hash>/).")
def design(rig: Path | None, out: Path | None) -> None:
    """Check each finger's loops with its own model: poles, zeros, stable gain ranges, figures.

    Exit 1 when a loop is unstable.
    """
    from softgrip_lab.cli_design import design_figures, design_folder, design_lines
    from softgrip_lab.engine.design_gate import design_checks

    rig_file = _rig_or_exit(rig)
    folder = out or design_folder(rig)
    if folder.exists() and not folder.is_dir():  # before any line is printed or file written
        _fail(f"--out {folder}: exists and is not a folder; choose another --out", EXIT_INVALID)
    checks = design_checks(rig_file)
    for line in design_lines(rig_file, checks):
        click.echo(line)
    label = f"{rig_file.name} ({rig})" if rig is not None else None
    try:
        written = design_figures(rig_file, folder, label)
    except OSError as exc:
        _fail(f"--out {folder}: cannot write the figures: {exc.strerror or exc}", EXIT_FAILED)
    for path in written:
        click.echo(f"wrote {path}", err=True)
    click.echo(str(folder))
    sys.exit(0 if all(c.ok for c in checks.values()) else EXIT_FAILED)


@cli.group()
def devices() -> None:
    """Device drivers of a rig."""


@devices.command("check")
@click.option("--rig", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Rig file whose devices to check.")
def devices_check(rig: Path) -> None:
    """Open each device of RIG, read it once, vent, and print a table. Exit 1 if any fails."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from softgrip_lab.engine.devcheck import check_devices

    rig_file = _rig_or_exit(rig)
    checks = check_devices(rig_file)
    table = Table(title=f"devices of rig {rig_file.name}")
    for col in ("device", "driver", "status", "latency ms", "answer"):
        table.add_column(col)
    for c in checks:
        status = "[green]ok[/green]" if c.ok else "[red]FAILED[/red]"
        latency = "" if not c.ok else f"{c.latency_ms:.2f}"
        table.add_row(c.role, c.driver, status, latency, escape(c.detail))
    Console(width=160).print(table)
    sys.exit(0 if all(c.ok for c in checks) else EXIT_FAILED)


@cli.group()
def vision() -> None:
    """Marker tracking on recorded video or a live camera."""


@vision.command("measure")
@click.argument("video", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--rig", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Rig file whose marker settings to use (default: the twin's colors).")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="CSV of bending per frame per finger (default: VIDEO with .csv).")
@click.option("--overlay", type=click.Path(path_type=Path), default=None,
              help="Annotated frames: a video (.mp4/.avi) or a folder of PNGs.")
@click.option("--fps", type=float, default=10.0, show_default=True,
              help="Frame rate of the video (for t_s and the overlay video).")
def vision_measure(video: Path, rig: Path | None, out: Path | None, overlay: Path | None,
                   fps: float) -> None:
    """Bending per frame per finger from a recorded video or image sequence (frame_%04d.png)."""
    from softgrip_lab.cli_vision import measure_video
    from softgrip_lab.engine.rigfile import load_rig

    try:
        rig_file, _ = load_rig(rig)
        out = out or video.with_suffix(".csv")
        n, misses = measure_video(video, rig_file, out, overlay, fps)
    except ValidationFailed as exc:
        click.echo(str(exc), err=True)
        sys.exit(EXIT_INVALID)
    except SglabError as exc:
        _fail(str(exc), EXIT_INVALID)
    gaps = ", ".join(f"{f} missing in {k}" for f, k in misses.items())
    click.echo(f"{n} frames measured ({gaps})", err=True)
    click.echo(str(out))


@vision.command("snapshot")
@click.option("--rig", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Rig file with a camera (devices.bending.driver: camera).")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path),
              default=Path("snapshot.png"), show_default=True, help="Annotated PNG to write.")
def vision_snapshot(rig: Path, out: Path) -> None:
    """Save one annotated frame of the live camera, for setting the HSV ranges."""
    from softgrip_lab.cli_vision import describe, snapshot
    from softgrip_lab.engine.rigfile import load_rig

    try:
        m = snapshot(load_rig(rig)[0], out)
    except ValidationFailed as exc:
        click.echo(str(exc), err=True)
        sys.exit(EXIT_INVALID)
    except SglabError as exc:
        _fail(str(exc), EXIT_FAILED)
    for line in describe(m):
        click.echo(line, err=True)
    click.echo(str(out))


def main() -> None:
    """Console-script entry point: the interrupt handler first, before any heavy import.

    An interrupt outside a run's own handling (start-up, another command) still vents what is
    open and exits 130, without a traceback.
    """
    interrupts.install()
    try:
        interrupts.checkpoint("startup")
        cli()
    except RunInterrupted as exc:
        rig = sys.modules.get("softgrip_lab.engine.rig")
        failures = rig.close_open_rigs() if rig is not None else []
        if failures:
            _fail(f"DANGER: {exc}; then venting failed: {'; '.join(failures)}", EXIT_VENT)
        _fail(str(exc), EXIT_INTERRUPTED)
