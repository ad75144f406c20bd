"""Rebuild a run's tables from its directory alone (finished, aborted or killed).

summary.csv is the run's own record, and ``--resume`` redoes exactly the trials it lacks. So the
report rewrites it only for a run that has ended (manifest status completed, failed or aborted),
and then keeps its set of trials: a trial the run never recorded (one a kill or Ctrl-C cut short)
is not added, or resume would take it for done. A run still going, or killed (manifest
``running``), is only read; the report shows its missing trials, rebuilt from their events, in
memory. Unchanged text is not rewritten (the file, and anyone holding it open, keep it).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from softgrip_lab.data.atomic import write_text_atomic
from softgrip_lab.data.measures import evaluate_measures, run_d_bias
from softgrip_lab.data.reader import RunData, load_run
from softgrip_lab.data.summary import summary_columns, summary_row
from softgrip_lab.data.writer import summary_text
from softgrip_lab.errors import ConfigError
from softgrip_lab.protocol.loader import LoadedProtocol, load_protocol_text

_ENDED = ("completed", "failed", "aborted")


def _trial_outcome(events: list[dict[str, Any]]) -> tuple[dict[str, Any], str, str]:
    """(start event, status, reason) of a trial from its events; unfinished trials are aborted."""
    start = next((e for e in events if e.get("event") == "trial_start"), {})
    end = next((e for e in reversed(events) if e.get("event") == "trial_end"), None)
    if end is None:
        return start, "aborted", "the trial did not finish (no trial_end event): the run was killed"
    return start, str(end.get("status")), str(end.get("reason") or "")


def _recorded(summary: pd.DataFrame) -> set[int]:
    """The trials summary.csv has a row for (what resume counts as done)."""
    if summary.empty or "trial" not in summary:
        return set()
    return set(pd.to_numeric(summary["trial"], errors="coerce").dropna().astype(int))


def _rows_to_rebuild(run: RunData) -> tuple[list[int] | None, str | None]:
    """The trials whose rows the report may rewrite, or None and why summary.csv stays as is."""
    status = run.manifest.get("status")
    if status not in _ENDED:
        return None, (f"the run has not ended (manifest status {status!r}: still running, or "
                      "killed): summary.csv is left as the run wrote it, for --resume; trials "
                      "missing from it are rebuilt from their events in this report only")
    recorded = _recorded(run.summary)
    if status == "completed" and not recorded:  # a finished run's lost table: every trial ended
        return list(run.trial_indexes), None
    return [i for i in run.trial_indexes if i in recorded], None


def _row(run: RunData, loaded: LoadedProtocol, index: int, varied: list[str]
         ) -> tuple[dict[str, Any], str, str]:
    """One trial's summary row recomputed from its samples and events; its status and reason."""
    events = run.events(index)
    start, status, reason = _trial_outcome(events)
    values = dict(start.get("values") or {})
    protocol = loaded.resolve(values)
    measures = evaluate_measures(protocol.measures, run.samples(index), events,
                                 protocol.steps,  # type: ignore[attr-defined]
                                 run_d_bias(run.manifest, protocol))
    drawn = dict(start.get("varied") or {})
    row = summary_row(index, start.get("repeat", ""), values, status, reason, measures,
                      varied={k: drawn.get(k) for k in varied} if varied else None,
                      sample=start.get("sample"))
    return row, status, reason


def rebuild_reports(run_dir: Path) -> list[str]:
    """Recompute the measures of an ended run's recorded trials into summary.csv (see the module
    docstring for when it is left alone); returns notes on what is missing."""
    run = load_run(run_dir)
    indexes, why = _rows_to_rebuild(run)
    if indexes is None:
        return [str(why)]
    if run.protocol_text is None:
        raise ConfigError(f"{run_dir}: no protocol.yaml; cannot recompute the measures")
    loaded = load_protocol_text(run.protocol_text, str(Path(run_dir) / "protocol.yaml"))
    swept = list(run.manifest.get("swept", loaded.swept_names))
    varied = list(run.manifest.get("varied", loaded.varied_names))
    rows, notes = [], []
    for index in indexes:
        row, status, reason = _row(run, loaded, index, varied)
        rows.append(row)
        if status == "aborted":
            notes.append(f"trial {index}: {reason}")
    expected = run.manifest.get("n_trials")
    if expected is not None and len(rows) < int(expected):
        notes.append(f"{len(rows)} of {expected} trials are in summary.csv; the rest never "
                     "started or did not finish (sglab run --resume runs them)")
    path = Path(run_dir) / "summary.csv"
    text = summary_text(rows, summary_columns(swept, loaded.model.measures, varied))
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        write_text_atomic(path, text)
    return notes
