"""``sglab run``: load, run with a progress display on the terminal, print the run directory.

Everything heavy (rich, the engine, pandas) is imported when the command runs.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from softgrip_lab.cli.common import FILE, SEED, executor_options
from softgrip_lab.core import interrupts
from softgrip_lab.core.errors import ConfigError, ExpectationFailed, RunInterrupted, TrialFailed

if TYPE_CHECKING:
    from rich.console import Console
    from rich.progress import Progress, TaskID

    from softgrip_lab.protocol.loader import TrialPoint
    from softgrip_lab.run.runner import Run, RunOptions
    from softgrip_lab.trial.loop import TrialOutcome

RUN_DIR = click.Path(file_okay=False, path_type=Path)


@click.command("run")
@click.argument("protocol", type=FILE, required=False)
@click.option(
    "--rig",
    type=FILE,
    default=None,
    help="Rig file (default: rigs/sim.yaml beside the protocol, else the built-in twin).",
)
@click.option(
    "--out",
    type=RUN_DIR,
    default=None,
    help="Run directory (default: reports/<protocol name>/<UTC timestamp>/).",
)
@click.option(
    "--seed", type=SEED, default=None, help="Run seed; trial seeds derive from it [default: 0]."
)
@click.option(
    "--set",
    "sets",
    multiple=True,
    metavar="NAME=VALUE",
    help="Override a parameter's default; a swept parameter is pinned to the value.",
)
@executor_options("Trials in parallel processes (simulated rigs only).")
@click.option(
    "--resume",
    "resume",
    type=RUN_DIR,
    default=None,
    metavar="RUN_DIR",
    help="Continue an unfinished run from its first unfinished trial.",
)
@click.option(
    "--retry-failed",
    is_flag=True,
    help="With --resume: also redo the trials lost to the infrastructure (a worker "
    "that died, a full disk); --resume lists them.",
)
@click.option(
    "--fault",
    "faults",
    multiple=True,
    metavar="SPEC",
    help="Inject a fault (simulated or emulated devices), e.g. loadcell:status_fault@2.5 "
    "or valves:disconnect@1.0,trials=3; docs/reliability.md.",
)
@click.option("--quiet", "-q", is_flag=True, help="No progress bar and no stats table.")
@click.option(
    "--no-report", is_flag=True, help="Skip stats.csv, fits.csv, figures/ and report.pdf."
)
@click.option(
    "--record-video",
    is_flag=True,
    help="Simulated rig: render the fingers and record trials/NNN/camera.avi "
    "(an observer: the data are the same as without it).",
)
def command(quiet: bool, no_report: bool, **options: Any) -> None:
    """Run PROTOCOL (or --resume RUN_DIR); prints the run directory as the last line.

    Exit 1 if any trial failed, or a completed trial failed an ``expect:`` check (the exit
    codes: sglab --help).
    """
    request = RunRequest(**options)  # the options above are its fields, by name
    interrupts.install()  # main() did it first; again for in-process callers (CliRunner)
    run_dir, status = run_command(request, quiet, not no_report)
    click.echo(str(run_dir))
    from softgrip_lab.data.expect_events import expect_failures_in

    failed = expect_failures_in(run_dir)
    if status != "completed":
        if failed:
            click.echo(f"sglab: {expect_message(failed)}", err=True)
        sys.exit(TrialFailed.exit_code)
    if failed:
        raise ExpectationFailed(expect_message(failed))


def expect_message(failed: Sequence[object]) -> str:
    """How many expectations failed, and the first :data:`MAX_SHOWN` of them, one a line."""
    shown = "\n  ".join(str(f) for f in failed[:MAX_SHOWN])
    more = f"\n  ... and {len(failed) - MAX_SHOWN} more" if len(failed) > MAX_SHOWN else ""
    return f"{len(failed)} expectation(s) failed (summary.csv, expect_failed):\n  {shown}{more}"


MAX_SHOWN = 20
"""Failed expectations listed on the terminal; the report and summary.csv list them all."""


def _values(tp: TrialPoint) -> str:
    return " ".join(f"{k}={v}" for k, v in tp.values.items())


class ProgressObserver:
    """A rich progress bar: trial i of N, the current step, elapsed time and ETA."""

    def __init__(self, progress: Progress, total: int, done: int = 0) -> None:
        self.progress = progress
        self.task: TaskID = progress.add_task("", total=total, step="", completed=done)
        self.failed: list[str] = []

    def trial_started(self, tp: TrialPoint) -> None:
        """Show which trial runs."""
        self.progress.update(self.task, description=f"trial {tp.index + 1} {_values(tp)}".strip())

    def step_started(self, tp: TrialPoint, label: str, t_s: float) -> None:
        """Show the current step."""
        self.progress.update(self.task, step=label)

    def trial_finished(self, tp: TrialPoint, outcome: TrialOutcome, done: int) -> None:
        """Advance the bar; remember failures for the end."""
        if outcome.status != "completed":
            where = _values(tp) or "no sweep"
            self.failed.append(f"trial {tp.index} ({where}): {outcome.status}: {outcome.reason}")
        self.progress.update(self.task, completed=done)


def make_progress(console: Console, enabled: bool) -> Progress:
    """The progress bar's columns (disabled: prints nothing)."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        TextColumn("{task.fields[step]}"),
        console=console,
        disable=not enabled,
    )


def report_command(run_dir: Path, console: Console, show_table: bool) -> None:
    """Write the run's reports; print what was missing, and the stats table on a terminal."""
    from softgrip_lab.report import stats_table, write_reports

    for note in write_reports(run_dir):
        console.print(f"report: {note}", markup=False, highlight=False)
    if show_table:
        table = stats_table(run_dir)
        if not table.empty:
            console.print(
                table.to_string(index=False, float_format=lambda v: f"{v:.4g}"),
                markup=False,
                highlight=False,
            )


@dataclass
class RunRequest:
    """What ``sglab run`` was asked for: its options, field by field (but --quiet, --no-report)."""

    protocol: Path | None
    rig: Path | None = None
    out: Path | None = None
    seed: int | None = None
    sets: tuple[str, ...] = ()
    workers: int = 1
    executor: str = "local"
    scheduler: str | None = None
    resume: Path | None = None
    record_video: bool = False
    faults: tuple[str, ...] = ()
    retry_failed: bool = False

    def options(self, observer: ProgressObserver) -> RunOptions:
        """The runner's options."""
        from softgrip_lab.run import runner
        from softgrip_lab.trial.operator import TerminalOperator

        seed = 0 if self.seed is None else self.seed  # None: not given (0 is a seed)
        # prompts go to stderr, so that stdout stays the run directory alone
        return runner.RunOptions(
            seed,
            self.workers,
            self.executor,
            self.scheduler,
            TerminalOperator.for_stdin(),
            observer,
            self.record_video,
        )


def _check_resume(req: RunRequest) -> None:
    """--resume takes protocol, rig, seed and --set values from the run; refuse others."""
    given = [
        name
        for name, value in (
            ("PROTOCOL", req.protocol),
            ("--rig", req.rig),
            ("--out", req.out),
            ("--seed", req.seed),
            ("--set", req.sets),
            ("--fault", req.faults),
        )
        if value is not None and value != ()
    ]  # --seed 0 is given, too
    if given:
        raise ConfigError(
            "--resume continues the run as it was started, with the protocol, rig, "
            f"seed and --set values of its manifest: drop {', '.join(given)}"
        )


def _start(req: RunRequest, progress: Progress) -> tuple[Run, ProgressObserver]:
    """Start a new run or resume one, with the progress observer."""
    from softgrip_lab.preflight.limit_gate import load_checked
    from softgrip_lab.protocol.loader import parse_overrides
    from softgrip_lab.rig.fault_schedule import with_faults
    from softgrip_lab.rig.rigfile import load_rig
    from softgrip_lab.run.resume import plan_resume, resume_run
    from softgrip_lab.run.runner import run_loaded

    if req.resume is not None:
        _check_resume(req)
        plan = plan_resume(req.resume, retry_failed=req.retry_failed)
        for line in plan.notes():
            print(line, file=sys.stderr)
        observer = ProgressObserver(progress, plan.loaded.n_trials, done=len(plan.done_rows))
        return resume_run(plan, req.options(observer)), observer
    if req.retry_failed:
        raise ConfigError("--retry-failed redoes the failed trials of a run: use it with --resume")
    if req.protocol is None:
        raise ConfigError("sglab run: give a PROTOCOL file, or --resume RUN_DIR")
    rig_file, rig_path = load_rig(req.rig, req.protocol)
    loaded = load_checked(req.protocol, rig_file, rig_path, parse_overrides(req.sets))
    rig_file = with_faults(rig_file, req.faults)
    observer = ProgressObserver(progress, loaded.n_trials)
    return run_loaded(loaded, rig_file, rig_path, req.out, options=req.options(observer)), observer


def run_command(req: RunRequest, quiet: bool, report: bool = True) -> tuple[Path, str]:
    """Validate, run with progress on stderr (a terminal only), report; (run dir, status)."""
    from rich.console import Console

    console = Console(stderr=True)
    progress = make_progress(console, not quiet and console.is_terminal)
    with progress:
        result, observer = _start(req, progress)
    during = "while the reports were written"
    try:
        if not quiet:
            for line in observer.failed:
                print(line, file=sys.stderr)
        if report:
            interrupts.checkpoint("report")
            report_command(result.dir, console, show_table=not quiet and console.is_terminal)
        during = "at shutdown"
        interrupts.checkpoint("shutdown")
    except RunInterrupted as exc:
        raise abort_after_trials(result.dir, exc, during) from None
    return result.dir, result.status


def abort_after_trials(run_dir: Path, exc: RunInterrupted, during: str) -> RunInterrupted:
    """An interrupt after the trials ended: the manifest says aborted, with the signal, and
    keeps the status the trials had ended with; the exception to raise."""
    from softgrip_lab.data.manifest import read_manifest, write_manifest

    with interrupts.deferred_signals():
        manifest = read_manifest(run_dir)
        ended, why = manifest.status, manifest.reason
        write_manifest(
            run_dir,
            manifest.updated(
                status="aborted",
                signal=exc.signal or "SIGINT",
                trials_status=ended,
                reason=f"{exc} {during}, after the trials had ended ({ended}"
                f"{': ' + why if why else ''}); sglab report rebuilds the reports",
            ),
        )
    return RunInterrupted(str(exc), run_dir, exc.signal)
