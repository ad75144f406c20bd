"""Rebuild a run's tables from its directory alone (finished, aborted or killed).

summary.csv is the run's own record, and ``--resume`` redoes exactly the trials it lacks, so a
report must not add one (a trial a kill or Ctrl-C cut short would then count as done). An
unfinished run, still going, killed (manifest ``running``) or stopped with trials left, is only
read: the report shows its missing trials, rebuilt from their events, in memory. The table of a
finished run (manifest completed, failed or aborted, every trial recorded) is recomputed from
the trials' data, keeping its set of trials, and rewritten only if its text changes (the file,
and anyone holding it open, keep it otherwise). The rewrite holds the run's lock, as a run or a
resume does: while another process holds it, the run is only read, whatever its manifest says.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from softgrip_lab.control.settings import ControllerGains
from softgrip_lab.core.errors import ConfigError
from softgrip_lab.data.atomic import write_text_atomic
from softgrip_lab.data.contact_score import (
    detection_columns,
    detection_measures,
    scores_detection,
)
from softgrip_lab.data.measures import evaluate_measures, missed_bounds, run_d_bias
from softgrip_lab.data.reader import RunData, load_run
from softgrip_lab.data.runlock import LOCK_NAME, RunLock, lock_holder
from softgrip_lab.data.summary import read_recorded, summary_columns, summary_row
from softgrip_lab.data.writer import summary_text
from softgrip_lab.protocol.expectations import trial_failures
from softgrip_lab.protocol.loader import LoadedProtocol, load_protocol_text

_ENDED = ("completed", "failed", "aborted")


def _trial_outcome(events: list[dict[str, Any]]) -> tuple[dict[str, Any], str, str]:
    """(start event, status, reason) of a trial from its events; unfinished trials are aborted."""
    start = next((e for e in events if e.get("event") == "trial_start"), {})
    end = next((e for e in reversed(events) if e.get("event") == "trial_end"), None)
    if end is None:
        return start, "aborted", "the trial did not finish (no trial_end event): the run was killed"
    return start, str(end.get("status")), str(end.get("reason") or "")


def _rows_to_rebuild(
    run: RunData, recorded: dict[int, dict[str, Any]]
) -> tuple[list[int] | None, str | None]:
    """The trials whose rows the report may rewrite, or None and why summary.csv stays as is."""
    status, n_trials = run.manifest.status, run.manifest.n_trials
    if status not in _ENDED:
        return None, (
            f"the run has not ended (manifest status {status!r}: still running, or "
            "killed): summary.csv is left as the run wrote it, for --resume; trials "
            "missing from it are rebuilt from their events in this report only"
        )
    if status == "completed" and not recorded:  # a finished run's lost table: every trial ended
        return list(run.trial_indexes), None
    if n_trials is None or len(recorded) < n_trials:
        return None, (
            f"the run is unfinished ({len(recorded)} of {n_trials} trials in "
            "summary.csv; sglab run --resume runs the rest): summary.csv is left as "
            "the run wrote it; the others are rebuilt from their events in this "
            "report only"
        )
    return sorted(recorded), None


def _row(
    run: RunData,
    loaded: LoadedProtocol,
    index: int,
    varied: list[str],
    recorded: dict[str, Any] | None,
    scored: bool = False,
) -> tuple[dict[str, Any], str, str]:
    """One trial's summary row recomputed from its samples and events, and its status and
    reason; the recorded row of a trial that never ended (its worker died) or has no folder is
    kept as it is. ``scored``: with the detection-scoring columns."""
    on_disk = index in run.trial_indexes
    events = run.events(index) if on_disk else []
    start, status, reason = _trial_outcome(events)
    ended = any(e.get("event") == "trial_end" for e in events)
    if recorded is not None and (not on_disk or not ended and recorded["status"] != "completed"):
        return dict(recorded), recorded["status"], recorded.get("reason") or ""
    values = dict(start.get("values") or {})
    protocol = loaded.resolve(values)
    samples = run.samples(index)
    measures = evaluate_measures(
        protocol.measures,
        samples,
        events,
        protocol.steps,  # type: ignore[attr-defined]
        run_d_bias(run.manifest, protocol),
        run.forces(index),
        params={**loaded.parameters, **values},
    )
    if scored:
        measures.update(detection_measures(events, samples, _duty_max(run)))
    if status == "completed":  # as the run wrote it: why a completed trial has empty values
        steps = protocol.steps  # type: ignore[attr-defined]
        reason = missed_bounds(protocol.measures, events, steps) or reason
    drawn = dict(start.get("varied") or {})
    row = summary_row(
        index,
        start.get("repeat", ""),
        values,
        status,
        reason,
        measures,
        varied={k: drawn.get(k) for k in varied} if varied else None,
        sample=start.get("sample"),
        expect_failed=_expect_failed(protocol, status, measures),
    )
    return row, status, reason


def _expect_failed(protocol: Any, status: str, measures: dict[str, float]) -> list[str] | None:
    """What the run wrote in expect_failed: the measures of a completed trial outside their
    bands (None without an ``expect:`` section)."""
    found = trial_failures(protocol.expect, status, measures)
    return None if found is None else [f.measure for f in found]


def _scored(run: RunData, steps: Any, header: list[str] | None) -> bool:
    """Whether the trials get the detection columns: as the run's summary.csv has them (a run
    recorded before the twin logged its truth has none), else if it ran on the twin."""
    if header is not None:
        return set(detection_columns()) <= set(header)
    return scores_detection(run.manifest.rig.clock == "simulated", steps)


def _duty_max(run: RunData) -> float:
    """The duty limit the run's rig had (%; a protocol cannot change it), else the default."""
    rig = run.manifest.rig.controller.duty_max_pct
    return float(rig) if rig is not None else ControllerGains().duty_max_pct


def _lock(run_dir: Path) -> tuple[RunLock | None, str | None]:
    """The run's lock, taken without waiting (None for a run from before the lock, which the
    manifest alone describes), or None and the line saying which process holds it."""
    if not (run_dir / LOCK_NAME).exists():  # creating it would hide that from --resume
        return None, None
    try:
        return RunLock.acquire(run_dir), None
    except ConfigError:
        who = lock_holder(run_dir)
        if who is None:  # nobody holds it: the folder cannot be written (an archive), only read
            return None, None
        return None, (
            f"run directory {run_dir} is in use by process {who} "
            "(a run or resume in progress): summary.csv and manifest.json are left as "
            "they are; trials missing from summary.csv are rebuilt in this report only"
        )


def rebuild_reports(run_dir: Path) -> list[str]:
    """Recompute the measures of an ended run's recorded trials into summary.csv (see the module
    docstring for when it is left alone); returns notes on what is missing."""
    lock, busy = _lock(Path(run_dir))
    if busy is not None:
        return [busy]
    try:
        return _rebuild(run_dir)
    finally:
        if lock is not None:
            lock.release()


def _rebuild(run_dir: Path) -> list[str]:
    """:func:`rebuild_reports` with the run's lock held (or a run from before the lock)."""
    run = load_run(run_dir)
    table = read_recorded(run_dir)
    recorded = table.by_trial()
    indexes, why = _rows_to_rebuild(run, recorded)
    if indexes is None:
        return [str(why)]
    if run.protocol_text is None:
        raise ConfigError(f"{run_dir}: no protocol.yaml; cannot recompute the measures")
    loaded = load_protocol_text(run.protocol_text, str(Path(run_dir) / "protocol.yaml"))
    manifest = run.manifest
    swept = loaded.swept_names if manifest.swept is None else manifest.swept
    varied = loaded.varied_names if manifest.varied is None else manifest.varied
    scored = _scored(run, loaded.model.steps, table.columns)  # type: ignore[attr-defined]
    rows, notes = [], []
    for index in indexes:
        row, status, reason = _row(run, loaded, index, varied, recorded.get(index), scored)
        rows.append(row)
        if status == "aborted":
            notes.append(f"trial {index}: {reason}")
    expected = manifest.n_trials
    if expected is not None and len(rows) < expected:
        notes.append(f"{len(rows)} of {expected} trials have data; the rest never started")
    path = Path(run_dir) / "summary.csv"
    expect = loaded.model.expect is not None
    measures = [*loaded.model.measures, *(detection_columns() if scored else [])]
    text = summary_text(rows, summary_columns(swept, measures, varied, expect))
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        write_text_atomic(path, text)
    return notes
