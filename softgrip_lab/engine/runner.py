"""Run a whole protocol: every trial of its sweep, streamed into one run directory."""

from __future__ import annotations

import hashlib
import sys
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import pandas as pd

from softgrip_lab import __version__
from softgrip_lab.data.reader import read_csv_tolerant
from softgrip_lab.data.summary import summary_columns
from softgrip_lab.data.summary_stream import SummaryStream
from softgrip_lab.data.writer import FinalStatus, RunWriter, make_run_dir
from softgrip_lab.engine.design_gate import preflight
from softgrip_lab.engine.limit_gate import load_checked
from softgrip_lab.engine.execute import ProtocolRecipe, TrialJob
from softgrip_lab.engine.operator import require_operator
from softgrip_lab.engine.pool import Executor, InlineExecutor, ProcessExecutor
from softgrip_lab.engine.rigfile import RigFile, load_rig, rig_summary
from softgrip_lab.engine.trial import Operator, TrialOutcome, finger_settings
from softgrip_lab.errors import ConfigError, RunInterrupted
from softgrip_lab.protocol.loader import LoadedProtocol, TrialPoint


class RunObserver(Protocol):
    """Told about a run's progress (the CLI's progress bar); every method is optional to use."""

    def trial_started(self, tp: TrialPoint) -> None:
        """A trial is about to run."""

    def step_started(self, tp: TrialPoint, label: str, t_s: float) -> None:
        """A trial's step started at trial time ``t_s``."""

    def trial_finished(self, tp: TrialPoint, outcome: TrialOutcome, done: int) -> None:
        """A trial ended; ``done`` trials have ended so far."""


class _ObservedWriter:
    """A trial writer that also reports step starts to an observer (samples pass straight on)."""

    def __init__(self, tw: Any, tp: TrialPoint, observer: RunObserver) -> None:
        self.append = tw.append  # the hot path: no extra call per tick
        self.dir = tw.dir
        self._tw, self._tp, self._observer = tw, tp, observer

    def event(self, kind: str, t_s: float, /, **data: Any) -> None:
        """Write the event; tell the observer when a step starts."""
        self._tw.event(kind, t_s, **data)
        if kind == "step_start":
            label = f"{data['kind']} ({data['id']})" if data.get("id") else str(data["kind"])
            self._observer.step_started(self._tp, label, t_s)


def columns_of(loaded: LoadedProtocol) -> list[str]:
    """summary.csv columns of a protocol."""
    return summary_columns(loaded.swept_names, loaded.model.measures, loaded.varied_names)


@dataclass
class Run:
    """A finished (or stopped) run: its directory, manifest and summary table."""

    dir: Path
    manifest: dict[str, Any]
    summary: pd.DataFrame

    @property
    def status(self) -> str:
        """completed | failed | aborted."""
        return str(self.manifest.get("status"))


def make_executor(workers: int, executor: str, scheduler: str | None, rig: RigFile,
                  operator: Operator | None, observer: RunObserver | None) -> Executor:
    """The executor asked for on the command line; hardware rigs run one trial at a time."""
    if workers < 1:
        raise ConfigError(f"--workers {workers}: needs at least 1 worker")
    if not rig.simulated and (workers > 1 or executor != "local"):
        asked = f"--workers {workers}" + (f" --executor {executor}" if executor != "local" else "")
        raise ConfigError(
            f"{asked}: rig '{rig.name}' runs on hardware "
            "(clock: realtime); it has one gripper, so its trials run one at a time in this process")
    if executor == "dask":
        from softgrip_lab.engine.dask_executor import DaskExecutor

        return DaskExecutor(workers, scheduler)
    if scheduler is not None:
        raise ConfigError("--scheduler is for --executor dask")
    if workers > 1:
        return ProcessExecutor(workers)
    wrap = (lambda tp: lambda tw: _ObservedWriter(tw, tp, observer)) if observer else None
    return InlineExecutor(operator, wrap)


class RunExecutor:
    """Hands a run's trials to an executor and gathers what comes back into the run directory."""

    def __init__(self, loaded: LoadedProtocol, rig: RigFile, writer: RunWriter, seed: int,
                 executor: Executor, observer: RunObserver | None = None,
                 done_rows: Sequence[Mapping[str, Any]] = (), record_video: bool = False) -> None:
        self.loaded, self.rig, self.writer, self.seed = loaded, rig, writer, seed
        self.executor, self.observer = executor, observer
        self.record_video = record_video
        self.summary = SummaryStream(writer.dir / "summary.csv", columns_of(loaded), done_rows)
        self.worst: dict[str, float] = {"max_lateness_ms": 0.0, "p99_lateness_ms": 0.0,
                                        "median_lateness_ms": 0.0, "overruns": 0,
                                        "missed_deadlines": 0, "ticks": 0}
        self._stop: str | None = None

    @property
    def rows(self) -> list[dict[str, Any]]:
        """The summary rows so far, by trial."""
        return self.summary.sorted_rows()

    def _jobs(self, todo: Sequence[TrialPoint]) -> Iterator[TrialJob]:
        """The trials' jobs, until a failure under ``on_failure: stop``."""
        recipe = ProtocolRecipe.of(self.loaded)
        for tp in todo:
            if self._stop is not None:
                return
            if self.observer:
                self.observer.trial_started(tp)
            yield TrialJob(recipe, self.rig, str(self.writer.dir), self.seed, tp, self.record_video)

    def _merge_timing(self, timing: Mapping[str, float | int]) -> None:
        """Worst trial's lateness figures; counts summed over trials."""
        if not timing:
            return
        for key in ("max_lateness_ms", "p99_lateness_ms", "median_lateness_ms"):
            self.worst[key] = max(self.worst[key], float(timing[key]))
        for key in ("overruns", "missed_deadlines", "ticks"):
            self.worst[key] += int(timing[key])

    def on_failure(self) -> str:
        """The protocol's failure policy, else continue in simulation and stop on hardware."""
        policy = self.loaded.model.on_failure
        return policy or ("continue" if self.rig.simulated else "stop")

    def run_all(self, todo: Sequence[TrialPoint] | None = None) -> tuple[str, str | None]:
        """Run ``todo`` (default: every trial); with on_failure: stop, no new trial starts after
        a failure (those already running in parallel finish). Returns status and reason."""
        todo = list(self.loaded.trials(self.seed)) if todo is None else list(todo)
        points = {tp.index: tp for tp in todo}
        for result in self.executor.run(self._jobs(todo)):
            tp, outcome = points[result.index], result.outcome
            self.summary.append(result.row)
            self._merge_timing(outcome.timing)
            if self.observer:
                self.observer.trial_finished(tp, outcome, len(self.summary.rows))
            if outcome.status != "completed" and self.on_failure() == "stop" and self._stop is None:
                self._stop = f"trial {tp.index} {outcome.status} (on_failure: stop): {outcome.reason}"
        self.summary.finalize()
        return self._status()

    def _status(self) -> tuple[str, str | None]:
        rows = self.summary.rows.values()
        failed = sum(r["status"] != "completed" for r in rows)
        left = self.loaded.n_trials - len(self.summary.rows)
        if self._stop is not None:
            return "failed", f"stopped after {self._stop}; {left} trials not run"
        if failed:
            return "failed", f"{failed} of {self.loaded.n_trials} trials did not complete"
        return "completed", None


@dataclass
class RunOptions:
    """How to run: seed, where trials run, the operator and the progress observer."""

    seed: int = 0
    workers: int = 1
    executor: str = "local"
    scheduler: str | None = None
    operator: Operator | None = None
    observer: RunObserver | None = None
    record_video: bool = False


def rig_sha256(rig: RigFile) -> str:
    """sha256 of the rig as validated (calibration included; comments and layout do not count)."""
    return hashlib.sha256(rig.model_dump_json().encode()).hexdigest()


def run_loaded(loaded: LoadedProtocol, rig: RigFile, rig_path: str, out: Path | None = None,
               seed: int = 0, operator: Operator | None = None,
               observer: RunObserver | None = None, root: Path = Path("reports"),
               record_video: bool = False, options: RunOptions | None = None) -> Run:
    """Run a validated protocol on a rig; the run directory records everything."""
    opts = options or RunOptions(seed, operator=operator, observer=observer,
                                 record_video=record_video)
    if opts.record_video and not rig.simulated:
        raise ConfigError("--record-video renders the simulated fingers: it needs a simulated rig")
    require_operator(loaded, rig, opts.operator)
    executor = make_executor(opts.workers, opts.executor, opts.scheduler, rig, opts.operator,
                             opts.observer)
    executor.start()  # worker processes come up while the checks run
    try:
        writer = _open_run(loaded, rig, rig_path, out, root, opts, executor.workers)
    except BaseException:
        executor.close()
        raise
    runner = RunExecutor(loaded, rig, writer, opts.seed, executor, opts.observer,
                         record_video=opts.record_video)
    return drive(runner, loaded, None)


def _open_run(loaded: LoadedProtocol, rig: RigFile, rig_path: str, out: Path | None, root: Path,
              opts: RunOptions, workers: int) -> RunWriter:
    """Check the protocol against the rig, then create the run directory and its manifest."""
    warnings = preflight(loaded, rig, rig_path)
    writer = RunWriter(make_run_dir(out, loaded.name, root=root))
    writer.write_protocol(loaded.resolved_yaml())
    writer.start_manifest(
        protocol=loaded.name, protocol_path=loaded.path, protocol_sha256=loaded.sha256,
        overrides=dict(ProtocolRecipe.of(loaded).overrides),
        rig={**rig_summary(rig), "path": rig_path}, rig_sha256=rig_sha256(rig), seed=opts.seed,
        version=__version__, parameters=loaded.parameters, swept=loaded.swept_names,
        varied=loaded.varied_names, n_trials=loaded.n_trials,
        fingers={f: s.model_dump() for f, s in finger_settings(rig, loaded.model).items()},
        warnings=warnings, executor={"kind": opts.executor, "workers": workers},
    )
    for warning in warnings:
        print(warning, file=sys.stderr)
    return writer


def drive(runner: RunExecutor, loaded: LoadedProtocol, todo: Sequence[TrialPoint] | None) -> Run:
    """Run the trials; whatever happens, the summary is sorted and the manifest finished."""
    writer = runner.writer
    try:
        status, reason = runner.run_all(todo)
    except (KeyboardInterrupt, RunInterrupted) as exc:
        why = str(exc) or "interrupted by the operator (Ctrl-C)"
        _finish(runner, "aborted", why)
        raise RunInterrupted(why, writer.dir) from None
    except BaseException as exc:
        _finish(runner, "failed", f"{type(exc).__name__}: {exc}")
        raise
    finally:
        runner.executor.close()
    _finish(runner, status, reason)
    # read back: a resumed run's earlier rows are text, and this is what the reports see
    summary = read_csv_tolerant(writer.dir / "summary.csv")
    return Run(writer.dir, writer.manifest, summary.reindex(columns=columns_of(loaded)))


def _finish(runner: RunExecutor, status: FinalStatus, reason: str | None) -> None:
    runner.summary.finalize()
    runner.writer.finish(status, reason, trials_done=len(runner.summary.rows),
                         timing=runner.worst)


def run_protocol(path: str | Path, rig: str | Path | None = None, out: str | Path | None = None,
                 overrides: Mapping[str, Any] | None = None, seed: int = 0,
                 report: bool = False, workers: int = 1, executor: str = "local",
                 scheduler: str | None = None, operator: Operator | None = None) -> Run:
    """Validate and run a protocol file (in simulation unless the rig says otherwise).

    ``report=True`` also writes stats.csv, fits.csv, figures/ and report.pdf, as ``sglab run``
    does; off by default so that loops over many runs in a notebook stay fast. ``workers``,
    ``executor`` and ``scheduler`` are ``sglab run``'s ``--workers``, ``--executor`` and
    ``--scheduler``. ``operator(message)`` confirms ``prompt`` steps on a real rig: it returns
    once the operator has answered (it runs in a helper thread; the loop never waits for it),
    e.g. :class:`~softgrip_lab.engine.operator.TerminalOperator`; a real rig refuses a protocol
    with prompts without one.
    """
    rig_file, rig_path = load_rig(rig, path)
    loaded = load_checked(path, rig_file, rig_path, overrides)  # every problem at once
    options = RunOptions(seed, workers, executor, scheduler, operator)
    run = run_loaded(loaded, rig_file, rig_path, Path(out) if out is not None else None,
                     options=options)
    if report:
        from softgrip_lab.report import write_reports

        write_reports(run.dir)
    return run
