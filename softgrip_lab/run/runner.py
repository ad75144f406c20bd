"""Run a whole protocol: every trial of its sweep, streamed into one run directory."""

from __future__ import annotations

import hashlib
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import pandas as pd

from softgrip_lab.core.errors import ConfigError, DiskFull, RunInterrupted, VentFailed
from softgrip_lab.core.interrupts import checkpoint, deferred_signals
from softgrip_lab.core.version import __version__
from softgrip_lab.data.contact_score import detection_columns, scores_detection
from softgrip_lab.data.manifest import ExecutorRecord, FingerRecord, RigRecord, RunManifest
from softgrip_lab.data.manifest_check import absolute, manifest_checksums
from softgrip_lab.data.reader import read_csv_tolerant
from softgrip_lab.data.summary import summary_columns
from softgrip_lab.data.summary_stream import SummaryStream
from softgrip_lab.data.writer import FinalStatus, RunWriter, TrialWriter, claim_run_dir
from softgrip_lab.preflight.design_gate import preflight
from softgrip_lab.preflight.limit_gate import load_checked
from softgrip_lab.protocol.loader import LoadedProtocol, TrialPoint
from softgrip_lab.rig.assembly import NO_HOOKS, RigHooks, close_open_rigs
from softgrip_lab.rig.rigfile import RigFile, load_rig, rig_summary
from softgrip_lab.run.execute import ProtocolRecipe, TrialJob, TrialResult, unresolved_trial
from softgrip_lab.run.pool import Executor, InlineExecutor, ProcessExecutor
from softgrip_lab.trial.loop import Operator, TrialOutcome, no_ticks
from softgrip_lab.trial.operator import require_operator
from softgrip_lab.trial.spec import TrialResolver, finger_settings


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

    def __init__(self, tw: TrialWriter, tp: TrialPoint, observer: RunObserver) -> None:
        self.append = tw.append  # the hot path: no extra call per tick
        self.append_forces = tw.append_forces
        self.dir = tw.dir
        self._tw, self._tp, self._observer = tw, tp, observer

    def event(self, kind: str, t_s: float, /, **data: Any) -> None:
        """Write the event; tell the observer when a step starts."""
        self._tw.event(kind, t_s, **data)
        if kind == "step_start":
            label = f"{data['kind']} ({data['id']})" if data.get("id") else str(data["kind"])
            self._observer.step_started(self._tp, label, t_s)


def columns_of(loaded: LoadedProtocol, simulated: bool = False) -> list[str]:
    """summary.csv columns of a protocol; on a simulated rig with the contact detector armed,
    the detection-scoring columns after the measures."""
    steps = loaded.model.steps  # type: ignore[attr-defined]
    scored = detection_columns() if scores_detection(simulated, steps) else []
    measures = [*loaded.model.measures, *scored]
    expect = loaded.model.expect is not None
    return summary_columns(loaded.swept_names, measures, loaded.varied_names, expect=expect)


@dataclass
class Run:
    """A finished (or stopped) run: its directory, manifest and summary table."""

    dir: Path
    manifest: RunManifest
    summary: pd.DataFrame

    @property
    def status(self) -> str:
        """completed | failed | aborted."""
        return str(self.manifest.status)


def make_executor(
    workers: int,
    executor: str,
    scheduler: str | None,
    rig: RigFile,
    operator: Operator | None,
    observer: RunObserver | None,
    hooks: RigHooks = NO_HOOKS,
) -> Executor:
    """The executor asked for on the command line; hardware rigs run one trial at a time, and
    so do runs given ``hooks`` (they act in this process)."""
    if workers < 1:
        raise ConfigError(f"--workers {workers}: needs at least 1 worker")
    if not rig.simulated and (workers > 1 or executor != "local"):
        asked = f"--workers {workers}" + (f" --executor {executor}" if executor != "local" else "")
        raise ConfigError(
            f"{asked}: rig '{rig.name}' runs on hardware "
            "(clock: realtime); it has one gripper, so its trials run one at a time in this process"
        )
    if hooks and (workers > 1 or executor != "local"):
        raise ConfigError(
            f"--workers {workers} --executor {executor}: the run's rig hooks (a test bench's) "
            "act in this process; run its trials with --workers 1 --executor local"
        )
    if executor == "dask":
        from softgrip_lab.run.dask_executor import DaskExecutor

        return DaskExecutor(workers, scheduler)
    if scheduler is not None:
        raise ConfigError("--scheduler is for --executor dask")
    if workers > 1:
        return ProcessExecutor(workers)
    wrap = (lambda tp: lambda tw: _ObservedWriter(tw, tp, observer)) if observer else None
    return InlineExecutor(operator, wrap, hooks)


class RunExecutor:
    """Hands a run's trials to an executor and gathers what comes back into the run directory."""

    def __init__(
        self,
        loaded: LoadedProtocol,
        rig: RigFile,
        writer: RunWriter,
        seed: int,
        executor: Executor,
        observer: RunObserver | None = None,
        done_rows: Sequence[Mapping[str, Any]] = (),
        record_video: bool = False,
        fault: Callable[[TrialWriter, int], None] | None = None,
    ) -> None:
        self.loaded, self.rig, self.writer, self.seed = loaded, rig, writer, seed
        self.executor, self.observer = executor, observer
        self.record_video, self.fault = record_video, fault
        self.summary = SummaryStream(
            writer.dir / "summary.csv", columns_of(loaded, rig.simulated), done_rows
        )
        self.worst: dict[str, float] = dict(no_ticks())
        self._stop: str | None = None
        self._unresolved: list[TrialResult] = []

    @property
    def rows(self) -> list[dict[str, Any]]:
        """The summary rows so far, by trial."""
        return self.summary.sorted_rows()

    def _jobs(self, todo: Sequence[TrialPoint]) -> Iterator[TrialJob]:
        """The trials' jobs, each resolved once into its spec, until a failure under
        ``on_failure: stop``; a trial that cannot be resolved fails on its own."""
        resolve = TrialResolver(self.loaded, self.rig, self.seed)
        for tp in todo:
            if self._stop is not None:
                return
            checkpoint("trial")
            if self.observer:
                self.observer.trial_started(tp)
            try:
                spec = resolve(tp)
            except Exception as exc:  # noqa: BLE001 - its draws make an invalid rig: that trial's
                self._unresolved.append(unresolved_trial(self.loaded, tp, exc))
                continue
            yield TrialJob(spec, str(self.writer.dir), self.record_video, self.fault)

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

    def run_all(self, todo: Sequence[TrialPoint] | None = None) -> tuple[FinalStatus, str | None]:
        """Run ``todo`` (default: every trial); with on_failure: stop, no new trial starts after
        a failure (those already running in parallel finish). Returns status and reason."""
        todo = list(self.loaded.trials(self.seed)) if todo is None else list(todo)
        points = {tp.index: tp for tp in todo}
        for result in self.executor.run(self._jobs(todo)):
            self._take(points[result.index], result)
            self._take_unresolved(points)
        self._take_unresolved(points)
        self.summary.finalize()
        return self._status()

    def _take_unresolved(self, points: Mapping[int, TrialPoint]) -> None:
        """Record the trials that failed before a job could be made of them."""
        while self._unresolved:
            result = self._unresolved.pop(0)
            self._take(points[result.index], result)

    def _take(self, tp: TrialPoint, result: TrialResult) -> None:
        """Record one trial's result; under ``on_failure: stop`` a failure starts no more."""
        outcome = result.outcome
        self.summary.append(result.row)
        self._merge_timing(outcome.timing)
        if self.observer:
            self.observer.trial_finished(tp, outcome, len(self.summary.rows))
        if outcome.status != "completed" and self.on_failure() == "stop" and self._stop is None:
            self._stop = f"trial {tp.index} {outcome.status} (on_failure: stop): {outcome.reason}"

    def _status(self) -> tuple[FinalStatus, str | None]:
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
    fault: Callable[[TrialWriter, int], None] | None = None
    """A test's fault injection, carried by every trial job (see :class:`TrialJob`)."""
    hooks: RigHooks = NO_HOOKS
    """A test bench's hooks into the rig's assembly (see :class:`RigHooks`): in this process."""


def rig_sha256(rig: RigFile) -> str:
    """sha256 of the rig as validated (calibration included; comments and layout do not count)."""
    return hashlib.sha256(rig.model_dump_json().encode()).hexdigest()


def run_loaded(
    loaded: LoadedProtocol,
    rig: RigFile,
    rig_path: str,
    out: Path | None = None,
    seed: int = 0,
    operator: Operator | None = None,
    observer: RunObserver | None = None,
    root: Path = Path("reports"),
    record_video: bool = False,
    options: RunOptions | None = None,
    hooks: RigHooks = NO_HOOKS,
) -> Run:
    """Run a validated protocol on a rig; the run directory records everything. ``hooks``
    (without ``options``): a test bench's, see :class:`RigHooks`."""
    opts = options or RunOptions(
        seed, operator=operator, observer=observer, record_video=record_video, hooks=hooks
    )
    if opts.record_video and not rig.simulated:
        raise ConfigError("--record-video renders the simulated fingers: it needs a simulated rig")
    require_operator(loaded, rig, opts.operator)
    executor = make_executor(
        opts.workers, opts.executor, opts.scheduler, rig, opts.operator, opts.observer, opts.hooks
    )
    executor.start()  # worker processes come up while the checks run
    try:
        warnings = preflight(loaded, rig, rig_path)
        checkpoint("checks")
    except BaseException:
        executor.close()
        raise

    def open_run() -> RunExecutor:
        writer = _create_run(loaded, rig, rig_path, out, root, opts, executor.workers, warnings)
        return RunExecutor(
            loaded,
            rig,
            writer,
            opts.seed,
            executor,
            opts.observer,
            record_video=opts.record_video,
            fault=opts.fault,
        )

    return start_and_drive(executor, open_run, loaded, None)


def _create_run(
    loaded: LoadedProtocol,
    rig: RigFile,
    rig_path: str,
    out: Path | None,
    root: Path,
    opts: RunOptions,
    workers: int,
    warnings: list[str],
) -> RunWriter:
    """Claim the run directory (its lock is the claim), write protocol.yaml and the manifest."""
    claim = claim_run_dir(out, loaded.name, root=root)
    try:
        writer = RunWriter(claim.dir, lock=claim)
    except BaseException:
        claim.release()
        raise
    writer.write_protocol(loaded.resolved_yaml())
    head = RunManifest(
        protocol=loaded.name,
        protocol_path=absolute(loaded.path),
        protocol_sha256=loaded.sha256,
        overrides=dict(ProtocolRecipe.of(loaded).overrides),
        rig=RigRecord.model_validate({**rig_summary(rig), "path": absolute(rig_path)}),
        rig_sha256=rig_sha256(rig),
        seed=opts.seed,
        version=__version__,
        parameters=loaded.parameters,
        swept=list(loaded.swept_names),
        varied=list(loaded.varied_names),
        n_trials=loaded.n_trials,
        fingers={
            f: FingerRecord.model_validate(s.model_dump())
            for f, s in finger_settings(rig, loaded.model).items()
        },
        warnings=warnings,
        executor=ExecutorRecord(kind=opts.executor, workers=workers),
    )
    writer.start_manifest(head.updated(checksums=manifest_checksums(head.to_json_dict())))
    for warning in warnings:
        print(warning, file=sys.stderr)
    return writer


def start_and_drive(
    executor: Executor,
    open_run: Callable[[], RunExecutor],
    loaded: LoadedProtocol,
    todo: Sequence[TrialPoint] | None,
) -> Run:
    """Open the run with signals held (the directory gets its manifest, or nothing), then drive
    it; an interrupt before the first trial still finishes the manifest as aborted."""
    runner: RunExecutor | None = None
    try:
        with deferred_signals():
            runner = open_run()
        checkpoint("run_dir")
        return drive(runner, loaded, todo)
    except BaseException as exc:
        executor.close()
        if runner is None or runner.writer.manifest.status != "running":
            raise
        if isinstance(exc, (KeyboardInterrupt, RunInterrupted)):
            raise _aborted(runner, exc) from None
        _end(runner, "failed", f"{type(exc).__name__}: {exc}")
        raise


def drive(runner: RunExecutor, loaded: LoadedProtocol, todo: Sequence[TrialPoint] | None) -> Run:
    """Run the trials; whatever happens, open rigs are vented, the summary is sorted and the
    manifest finished (signals held meanwhile)."""
    writer = runner.writer
    try:
        status, reason = runner.run_all(todo)
    except (KeyboardInterrupt, RunInterrupted) as exc:
        raise _aborted(runner, exc) from None
    except BaseException as exc:
        runner.executor.close()
        _end(runner, "failed", f"{type(exc).__name__}: {exc}")
        raise
    finally:
        runner.executor.close()
    with deferred_signals():
        _finish(runner, status, reason)
    # read back: a resumed run's earlier rows are text, and this is what the reports see
    summary = read_csv_tolerant(writer.dir / "summary.csv")
    columns = columns_of(loaded, runner.rig.simulated)
    return Run(writer.dir, writer.manifest, summary.reindex(columns=columns))


def _end(runner: RunExecutor, status: FinalStatus, reason: str, **fields: Any) -> list[str]:
    """Vent every rig still open, then finish the manifest (signals held); what failed to vent."""
    with deferred_signals():
        failures = close_open_rigs()
        if failures:
            reason = f"{reason}; then venting failed: {'; '.join(failures)}"
        _finish(runner, status, reason, **fields)
    return failures


def _aborted(runner: RunExecutor, exc: BaseException) -> BaseException:
    """Stop the workers, vent, finish the manifest as aborted with the signal named; what to
    raise (a vent failure outranks the interrupt)."""
    runner.executor.close()
    why = str(exc) or "interrupted by the operator (Ctrl-C)"
    name = getattr(exc, "signal", None) or "SIGINT"  # a bare KeyboardInterrupt: Python's Ctrl-C
    failures = _end(runner, "aborted", why, signal=name)
    if failures:
        return VentFailed(f"venting the valves failed after the interrupt: {'; '.join(failures)}")
    return RunInterrupted(why, runner.writer.dir, name)


def _finish(runner: RunExecutor, status: FinalStatus, reason: str | None, **fields: Any) -> None:
    try:
        runner.summary.finalize()
    except DiskFull as exc:  # the rows streamed so far stay; readers sort them
        status, reason = "failed", reason or str(exc)
    runner.writer.finish(
        status, reason, trials_done=len(runner.summary.rows), timing=runner.worst, **fields
    )


def run_protocol(
    path: str | Path,
    rig: str | Path | None = None,
    out: str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
    seed: int = 0,
    workers: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    operator: Operator | None = None,
) -> Run:
    """Validate and run a protocol file (in simulation unless the rig says otherwise).

    The data only: :func:`softgrip_lab.api.run_protocol` (``softgrip_lab.run_protocol``) can
    also write the reports. ``workers``,
    ``executor`` and ``scheduler`` are ``sglab run``'s ``--workers``, ``--executor`` and
    ``--scheduler``. ``operator(message)`` confirms ``prompt`` steps on a real rig: it returns
    once the operator has answered (it runs in a helper thread; the loop never waits for it),
    e.g. :class:`~softgrip_lab.trial.operator.TerminalOperator`; a real rig refuses a protocol
    with prompts without one.
    """
    rig_file, rig_path = load_rig(rig, path)
    loaded = load_checked(path, rig_file, rig_path, overrides)  # every problem at once
    options = RunOptions(seed, workers, executor, scheduler, operator)
    return run_loaded(
        loaded, rig_file, rig_path, Path(out) if out is not None else None, options=options
    )
