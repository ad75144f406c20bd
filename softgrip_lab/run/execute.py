"""One trial as a self-contained job: what a worker process (or Dask worker) needs to run it.

A job carries the trial's resolved :class:`~softgrip_lab.trial.spec.TrialSpec` (picklable):
the worker validates nothing again. The trial's data go straight into
``<run dir>/trials/NNN/``; only the summary row, the outcome and the timing figures travel back.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from softgrip_lab.core.columns import SAMPLE_COLUMNS
from softgrip_lab.core.errors import DiskFull, RunInterrupted
from softgrip_lab.core.interfaces import TrialSink
from softgrip_lab.data.contact_score import detection_measures, scores_detection
from softgrip_lab.data.expect_events import record_expect_failures
from softgrip_lab.data.measures import evaluate_measures, event_appender, missed_bounds
from softgrip_lab.data.reader import read_csv_tolerant, read_jsonl_tolerant
from softgrip_lab.data.runlock import disk_full
from softgrip_lab.data.summary import summary_row
from softgrip_lab.data.writer import TrialWriter, trial_dir
from softgrip_lab.protocol.expectations import trial_failures
from softgrip_lab.protocol.loader import LoadedProtocol, TrialPoint
from softgrip_lab.protocol.models import ProtocolBase
from softgrip_lab.rig.assembly import NO_HOOKS, RigHooks, build_rig
from softgrip_lab.trial.loop import Operator, TrialOutcome, run_trial
from softgrip_lab.trial.spec import TrialSpec
from softgrip_lab.trial.spec import trial_seed as trial_seed  # where callers found it before


@dataclass(frozen=True)
class ProtocolRecipe:
    """How to load a protocol again: its text, path and ``--set`` values (the manifest's)."""

    text: str
    path: str
    overrides: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def of(cls, loaded: LoadedProtocol) -> ProtocolRecipe:
        """The recipe of a loaded protocol (overrides: the pinned and changed parameters)."""
        declared = loaded.doc.data.get("parameters") or {}
        changed = {
            k: v
            for k, v in loaded.parameters.items()
            if k in loaded.pinned or (k not in loaded.grid and declared.get(k) != v)
        }
        return cls(loaded.text, loaded.path, tuple(sorted(changed.items())))


@dataclass(frozen=True)
class TrialJob:
    """Everything one trial needs, picklable: its spec and where its data go."""

    spec: TrialSpec
    run_dir: str
    record_video: bool = False
    #: A test's fault injection (``softgrip_lab.testing``): called with the trial's writer and
    #: index in the process that runs the trial, before the trial starts.
    fault: Callable[[TrialWriter, int], None] | None = None

    @property
    def point(self) -> TrialPoint:
        """The trial's point (index, sweep values, repeat, draws)."""
        return self.spec.point


@dataclass
class TrialResult:
    """What comes back from a trial: its summary row, outcome and tick timing."""

    index: int
    row: dict[str, Any]
    outcome: TrialOutcome


def execute_trial(
    job: TrialJob,
    operator: Operator | None = None,
    observe: Callable[[TrialWriter], TrialSink] | None = None,
    hooks: RigHooks = NO_HOOKS,
) -> TrialResult:
    """Run one trial into its folder and compute its measures from what was written.

    ``observe(writer)`` may wrap the trial writer (the progress display's step reports);
    ``hooks`` reach the rig's assembly (in this process only: a test's HIL bench).
    """
    spec, tp = job.spec, job.spec.point
    folder = trial_dir(job.run_dir, tp.index)
    drawn = {"sample": tp.sample, "varied": dict(spec.varied)} if spec.varied else {}
    with TrialWriter(folder, SAMPLE_COLUMNS, keep_forces=spec.force_measures) as raw:
        if job.fault is not None:
            job.fault(raw, tp.index)
        tw = observe(raw) if observe else raw
        tw.event(
            "trial_start",
            0.0,
            trial=tp.index,
            repeat=tp.repeat,
            seed=spec.seed,
            values=tp.values,
            **drawn,
        )
        try:
            rig = build_rig(
                spec.rig,
                spec.protocol.object,
                spec.seed,
                record_dir=folder if job.record_video else None,
                trial=tp.index,
                hooks=hooks,
            )
        except RunInterrupted as exc:  # before the tick loop: no valve was commanded yet
            tw.event("trial_end", 0.0, status="aborted", reason=str(exc), dropouts={})
            raise
        outcome = run_trial(rig, spec, tw, operator)
    samples, events = (
        read_csv_tolerant(folder / "samples.csv"),
        read_jsonl_tolerant(folder / "events.jsonl"),
    )
    steps = spec.protocol.steps  # type: ignore[attr-defined]
    measures = evaluate_measures(
        spec.protocol.measures,
        samples,
        events,
        steps,
        spec.gains.d_bias_pct,
        raw.forces() if spec.force_measures else None,  # as forces.csv reads back, in memory
        # a trial that did not complete explains its empty windows itself
        warn=(
            event_appender(folder / "events.jsonl", outcome.duration_s)
            if outcome.status == "completed"
            else None
        ),
        params=spec.parameters,
    )
    if scores_detection(spec.rig.simulated, steps):
        measures.update(detection_measures(events, samples, spec.gains.duty_max_pct))
    # a completed trial has no reason of its own: the summary's says why a value is empty
    done = outcome.status == "completed"
    missed = missed_bounds(spec.protocol.measures, events, steps) if done else None
    failed = _expectations(spec.protocol, outcome, measures, folder / "events.jsonl")
    row = _row(tp, outcome, measures, dict(spec.varied), missed, failed)
    return TrialResult(tp.index, row, outcome)


def _expectations(
    protocol: ProtocolBase, outcome: TrialOutcome, measures: dict[str, float], events: Any
) -> list[str] | None:
    """The measures outside their ``expect:`` bands (None without an ``expect:`` section), each
    recorded as an event; only a completed trial is checked (a failed one has its reason)."""
    failures = trial_failures(protocol.expect, outcome.status, measures)
    if failures:
        record_expect_failures(events, outcome.duration_s, failures)
    return None if failures is None else [f.measure for f in failures]


#: How the reason of a trial lost to the infrastructure (a worker that died, a full disk)
#: begins: ``--resume --retry-failed`` redoes those trials, and only those.
INFRA_PREFIX = "infrastructure failure: "


#: The reason a worker gave a trial that found the disk full, before a full disk stopped the
#: run (it was not marked as the infrastructure's): such a run's lost trials are redone too.
_LEGACY_DISK_FULL = "worker error: DiskFull: no space left on device"


def is_infrastructure(reason: object) -> bool:
    """True for the reason of a trial that failed through no fault of its own."""
    return isinstance(reason, str) and reason.startswith((INFRA_PREFIX, _LEGACY_DISK_FULL))


#: Errors of the machine or the cluster, not of the trial (by name: Dask's are optional).
_INFRA_ERRORS = frozenset(
    {"KilledWorker", "CommClosedError", "CancelledError", "FutureCancelledError"}
)


def infrastructure_error(exc: BaseException) -> bool:
    """True for an error that says nothing about the trial: a full disk, no memory, a lost
    Dask worker or connection."""
    return isinstance(exc, (OSError, MemoryError, DiskFull)) or type(exc).__name__ in _INFRA_ERRORS


def full_disk(exc: BaseException, job: TrialJob) -> DiskFull | None:
    """``exc`` as a :class:`DiskFull` if it is one (the trial writer's, or any write's ENOSPC),
    else None: a worker sends it back instead of a result, and the run stops."""
    if isinstance(exc, DiskFull):
        return exc
    if isinstance(exc, OSError):
        full = disk_full(exc, exc.filename or trial_dir(job.run_dir, job.point.index), job.run_dir)
        return full if isinstance(full, DiskFull) else None
    return None


def lost_trial(job: TrialJob, reason: str, infra: bool = True) -> TrialResult:
    """The result of a trial whose worker died or raised: failed, no measures. ``infra``: the
    infrastructure lost it (the reason says so, and ``--retry-failed`` may redo it)."""
    reason = INFRA_PREFIX + reason if infra else reason
    protocol = job.spec.protocol
    varied = protocol.vary.parameters if protocol.vary else {}
    return _failed(job.point, reason, protocol.measures, varied, protocol.expect is not None)


def unresolved_trial(loaded: LoadedProtocol, tp: TrialPoint, exc: Exception) -> TrialResult:
    """The result of a trial that could not be resolved (its draws make an invalid rig): failed
    with the reason a worker gives a trial that raised, no measures."""
    reason = f"worker error: {type(exc).__name__}: {exc}"
    expect = loaded.model.expect is not None
    return _failed(tp, reason, loaded.model.measures, loaded.varied_names, expect)


def _failed(
    tp: TrialPoint, reason: str, measures: Iterable[str], varied: Iterable[str], expect: bool
) -> TrialResult:
    """A failed trial's result, its measures and draws NaN (none came back); ``expect``: the
    protocol has an ``expect:`` section (its column stays empty)."""
    outcome = TrialOutcome("failed", reason, 0.0, {})
    nan_measures, nan_varied = dict.fromkeys(measures, math.nan), dict.fromkeys(varied, math.nan)
    failed: list[str] | None = [] if expect else None
    row = _row(tp, outcome, nan_measures, nan_varied, expect_failed=failed)
    return TrialResult(tp.index, row, outcome)


def _row(
    tp: TrialPoint,
    outcome: TrialOutcome,
    measures: dict[str, float],
    varied: dict[str, float],
    missed: str | None = None,
    expect_failed: list[str] | None = None,
) -> dict[str, Any]:
    """The trial's summary.csv row (with its sample and draws when the protocol varies any);
    ``missed``: the reason of a completed trial whose measure windows never happened."""
    return summary_row(
        tp.index,
        tp.repeat,
        tp.values,
        outcome.status,
        outcome.reason or missed,
        measures,
        varied=varied or None,
        sample=tp.sample if varied else None,
        expect_failed=expect_failed,
    )
