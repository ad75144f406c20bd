"""Rebuild a run's tables from its directory alone (finished, aborted or killed)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from softgrip_lab.data.measures import evaluate_measures, run_d_bias
from softgrip_lab.data.reader import load_run
from softgrip_lab.data.summary import summary_columns, summary_row
from softgrip_lab.data.writer import RunWriter
from softgrip_lab.errors import ConfigError
from softgrip_lab.protocol.loader import load_protocol_text


def _trial_outcome(events: list[dict[str, Any]]) -> tuple[dict[str, Any], str, str]:
    """(start event, status, reason) of a trial from its events; unfinished trials are aborted."""
    start = next((e for e in events if e.get("event") == "trial_start"), {})
    end = next((e for e in reversed(events) if e.get("event") == "trial_end"), None)
    if end is None:
        return start, "aborted", "the trial did not finish (no trial_end event): the run was killed"
    return start, str(end.get("status")), str(end.get("reason") or "")


def rebuild_reports(run_dir: Path) -> list[str]:
    """Recompute every trial's measures and rewrite summary.csv; returns notes on what is missing."""
    run = load_run(run_dir)
    if run.protocol_text is None:
        raise ConfigError(f"{run_dir}: no protocol.yaml; cannot recompute the measures")
    loaded = load_protocol_text(run.protocol_text, str(Path(run_dir) / "protocol.yaml"))
    swept = list(run.manifest.get("swept", loaded.swept_names))
    varied = list(run.manifest.get("varied", loaded.varied_names))
    rows, notes = [], []
    for index in run.trial_indexes:
        events = run.events(index)
        start, status, reason = _trial_outcome(events)
        values = dict(start.get("values") or {})
        protocol = loaded.resolve(values)
        measures = evaluate_measures(protocol.measures, run.samples(index), events,
                                     protocol.steps,  # type: ignore[attr-defined]
                                     run_d_bias(run.manifest, protocol), run.forces(index))
        drawn = dict(start.get("varied") or {})
        rows.append(summary_row(index, start.get("repeat", ""), values, status, reason, measures,
                                varied={k: drawn.get(k) for k in varied} if varied else None,
                                sample=start.get("sample")))
        if status == "aborted":
            notes.append(f"trial {index}: {reason}")
    expected = run.manifest.get("n_trials")
    if expected is not None and len(rows) < int(expected):
        notes.append(f"{len(rows)} of {expected} trials have data; the rest never started")
    columns = summary_columns(swept, loaded.model.measures, varied)
    RunWriter(Path(run_dir)).write_summary(rows, columns)
    return notes
