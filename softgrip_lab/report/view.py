"""The run view: a run directory loaded for reporting, whatever state the run was left in.

Everything tolerates a partial run (killed, aborted, still running): what is missing becomes a
human note in :attr:`RunView.notes` instead of an exception.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from softgrip_lab.core.errors import ConfigError, SglabError
from softgrip_lab.core.userfile import read_user_text
from softgrip_lab.data.contact_score import detection_columns
from softgrip_lab.data.manifest import MANIFEST_NAME, RunManifest, read_manifest
from softgrip_lab.data.reader import read_csv_tolerant, read_jsonl_tolerant, read_samples
from softgrip_lab.data.summary import EXPECT_COLUMN
from softgrip_lab.data.writer import trial_dir

COMPLETED = "completed"
_FIXED = ("trial", "repeat", "status", "reason")


def is_missing(value: Any) -> bool:
    """True for None and float NaN."""
    return value is None or (isinstance(value, float) and math.isnan(value))


@dataclass
class RunView:
    """What a run directory holds, read tolerantly; ``notes`` says what is missing."""

    dir: Path
    manifest: RunManifest
    protocol: dict[str, Any] | None
    swept: list[str]
    measures: list[str]
    summary: pd.DataFrame
    trial_indexes: list[int]
    notes: list[str] = field(default_factory=list)
    cache: dict[str, Any] = field(default_factory=dict, repr=False)
    varied: list[str] = field(default_factory=list)
    """Parameters a ``vary:`` section drew per trial (summary.csv columns after the swept)."""

    @property
    def drawn_columns(self) -> list[str]:
        """``sample`` and the varied parameters: summary columns that are neither swept nor
        measured (none without a ``vary:`` section)."""
        return ["sample", *self.varied] if self.varied else []

    def note(self, text: str) -> None:
        """Add a note once."""
        if text not in self.notes:
            self.notes.append(text)

    def samples(self, index: int) -> pd.DataFrame | None:
        """Samples of trial ``index``; None (and a note) when missing, empty or unreadable."""
        path = trial_dir(self.dir, index) / "samples.csv"
        if not path.is_file():
            self.note(f"trial {index} has no samples.csv")
            return None
        try:
            data = read_samples(path)
        except ConfigError:  # corrupt, not cut short: no report may rest on it (located)
            raise
        except Exception as exc:  # noqa: BLE001 - a report states the problem and goes on
            self.note(f"trial {index}: samples.csv is unreadable ({type(exc).__name__}: {exc})")
            return None
        if data.empty or "t_s" not in data:
            self.note(f"trial {index} has no data (samples.csv has no rows)")
            return None
        return data

    def forces(self, index: int) -> pd.DataFrame | None:
        """forces.csv of trial ``index`` (the load cell's rate); None when missing or empty
        (a run from before forces.csv, or a trial cut short before its first flush)."""
        path = trial_dir(self.dir, index) / "forces.csv"
        try:
            data = read_csv_tolerant(path)
        except Exception as exc:  # noqa: BLE001 - a report states the problem and goes on
            self.note(f"trial {index}: forces.csv is unreadable ({type(exc).__name__}: {exc})")
            return None
        return data if len(data) and "t_s" in data else None

    def events(self, index: int) -> list[dict[str, Any]]:
        """Events of trial ``index``; empty (and a note) when missing; a corrupt line raises."""
        path = trial_dir(self.dir, index) / "events.jsonl"
        if not path.is_file():
            self.note(f"trial {index} has no events.jsonl")
            return []
        # a line cut short by kill -9 is dropped; a corrupt one raises, located (ConfigError)
        return read_jsonl_tolerant(path)

    @property
    def completed(self) -> pd.DataFrame:
        """The summary rows of completed trials."""
        return self.summary[self.summary["status"] == COMPLETED]

    @property
    def protocol_steps(self) -> list[dict[str, Any]]:
        """The protocol's steps as raw mappings (``${name}`` references unresolved)."""
        steps = (self.protocol or {}).get("steps")
        return [s for s in steps if isinstance(s, dict)] if isinstance(steps, list) else []


# -- loading ---------------------------------------------------------------------------------


def load_view(run_dir: Path | str) -> RunView:
    """Read a run directory tolerantly; ConfigError only if it is no run directory at all."""
    run = Path(run_dir)
    if not run.is_dir():
        raise ConfigError(f"not a run directory: {run} does not exist or is not a folder")
    notes: list[str] = []
    manifest = _read_manifest(run, notes)
    protocol = _read_protocol(run, notes)
    indexes = _trial_indexes(run)
    has_summary = (run / "summary.csv").is_file()
    if manifest.is_blank and protocol is None and not indexes and not has_summary:
        raise ConfigError(
            f"not a run directory: {run} has no manifest.json, protocol.yaml, summary.csv"
            " or trials/"
        )
    raw = _read_summary(run, notes)
    varied = _varied(manifest, protocol, raw)
    view = RunView(
        run,
        manifest,
        protocol,
        _swept(manifest, protocol, raw, varied),
        [],
        pd.DataFrame(),
        indexes,
        notes,
        varied=varied,
    )
    view.summary, view.measures = _summary_view(view, raw)
    _note_run_state(view)
    _note_empty_measures(view)
    return view


def _read_manifest(run: Path, notes: list[str]) -> RunManifest:
    """manifest.json; a blank one with a note when missing or bad."""
    if not (run / MANIFEST_NAME).is_file():
        notes.append("manifest.json is missing: no run metadata (status, seed, times)")
        return RunManifest()
    try:
        return read_manifest(run)
    except SglabError as exc:  # corrupt, too large, not UTF-8: the report goes on without it
        notes.append(f"manifest.json is unreadable ({exc}): no run metadata")
        return RunManifest()


def _read_protocol(run: Path, notes: list[str]) -> dict[str, Any] | None:
    """protocol.yaml as raw YAML data; None with a note when missing or bad."""
    path = run / "protocol.yaml"
    if not path.is_file():
        notes.append("protocol.yaml is missing: no step timeline, no CDF page")
        return None
    text = read_user_text(path, "protocol.yaml")  # not text: a located error, not a note
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        notes.append(f"protocol.yaml is unreadable ({type(exc).__name__}): no step timeline")
        return None
    return data if isinstance(data, dict) else None


def _trial_indexes(run: Path) -> list[int]:
    """Sorted indexes of the ``trials/<digits>/`` folders."""
    trials = run / "trials"
    if not trials.is_dir():
        return []
    return sorted(int(p.name) for p in trials.iterdir() if p.is_dir() and p.name.isdigit())


def _read_summary(run: Path, notes: list[str]) -> pd.DataFrame:
    """summary.csv as written; empty when missing or unreadable."""
    path = run / "summary.csv"
    if not path.is_file():
        return pd.DataFrame()
    try:
        return read_csv_tolerant(path)
    except Exception as exc:  # noqa: BLE001 - a report states the problem and goes on
        notes.append(f"summary.csv is unreadable ({type(exc).__name__}): rebuilt from the trials")
        return pd.DataFrame()


def _varied(
    manifest: RunManifest, protocol: Mapping[str, Any] | None, summary: pd.DataFrame
) -> list[str]:
    """The varied parameter names: the manifest's, else the protocol's ``vary.parameters``,
    else the summary.csv columns between ``repeat`` and ``status`` with a dot in their name (a
    varied path has one, a parameter name cannot)."""
    if manifest.varied is not None:
        return list(manifest.varied)
    vary = (protocol or {}).get("vary")
    params = vary.get("parameters") if isinstance(vary, dict) else None
    if isinstance(params, dict) or protocol is not None:
        return [str(k) for k in params] if isinstance(params, dict) else []
    cols = [str(c) for c in summary.columns]
    if "repeat" in cols and "status" in cols and cols.index("repeat") < cols.index("status"):
        return [c for c in cols[cols.index("repeat") + 1 : cols.index("status")] if "." in c]
    return []


def _swept(
    manifest: RunManifest,
    protocol: Mapping[str, Any] | None,
    summary: pd.DataFrame,
    varied: Sequence[str] = (),
) -> list[str]:
    """The swept parameter names: the manifest's, else the protocol's sweep grid, else the
    summary.csv columns between ``repeat`` and ``status`` (its layout) but the drawn ones."""
    if manifest.swept is not None:
        return list(manifest.swept)
    sweep = (protocol or {}).get("sweep")
    grid = sweep.get("grid") if isinstance(sweep, dict) else None
    if isinstance(grid, dict):
        return [str(k) for k in grid]
    cols = [str(c) for c in summary.columns]
    if "repeat" in cols and "status" in cols and cols.index("repeat") < cols.index("status"):
        drawn = {"sample", *varied} if varied else set()
        return [c for c in cols[cols.index("repeat") + 1 : cols.index("status")] if c not in drawn]
    return []


def _summary_view(view: RunView, summary: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """summary.csv, with rows rebuilt from events for trials it lacks; and the measure names."""
    if summary.empty or "trial" not in summary:
        if view.trial_indexes:
            view.note(
                "summary.csv is missing or empty: rebuilt from the trials' events "
                "(measures recomputed from samples)"
            )
        summary = pd.DataFrame(columns=["trial", "repeat", *view.swept, "status", "reason"])
    declared = (view.protocol or {}).get("measures")
    declared = [str(m) for m in declared] if isinstance(declared, dict) else []
    # the detection scoring has its own page (report/detection_pages.py), not a measure's
    other = {*_FIXED, EXPECT_COLUMN, *view.swept, *view.drawn_columns, *detection_columns()}
    measures = [c for c in summary.columns if c not in other]
    measures += [m for m in declared if m not in measures]
    known = set(pd.to_numeric(summary["trial"], errors="coerce").dropna().astype(int))
    missing = [i for i in view.trial_indexes if i not in known]
    if not view.swept and summary.empty:  # no manifest, protocol or summary: the events tell
        view.swept = _swept_from_events(view, missing)
    rows = [_rebuilt_row(view, i, measures) for i in missing]
    if rows:
        if known:
            listed = ", ".join(str(i) for i in missing)
            view.note(
                f"trial(s) {listed} not in summary.csv (the run stopped before writing "
                "them): rebuilt from their events"
            )
        summary = (
            pd.concat([summary, pd.DataFrame(rows)], ignore_index=True)
            if len(summary)
            else pd.DataFrame(rows)
        )
    columns = [
        "trial",
        "repeat",
        *view.drawn_columns[:1],
        *view.swept,
        *view.varied,
        "status",
        *measures,
        "reason",
        *([EXPECT_COLUMN] if EXPECT_COLUMN in summary else []),  # an expect: section's
    ]
    for col in columns:
        if col not in summary:
            summary[col] = np.nan
    summary["trial"] = pd.to_numeric(summary["trial"], errors="coerce")
    summary = summary.dropna(subset=["trial"]).astype({"trial": int})
    summary["status"] = ["unknown" if is_missing(v) else str(v) for v in summary["status"]]
    for col in ("reason", EXPECT_COLUMN)[: 1 + (EXPECT_COLUMN in summary)]:
        summary[col] = ["" if is_missing(v) else str(v) for v in summary[col]]
    for m in (*measures, *view.varied):
        summary[m] = pd.to_numeric(summary[m], errors="coerce")
    summary = summary.sort_values("trial", kind="stable").reset_index(drop=True)
    return summary[columns], measures


def _swept_from_events(view: RunView, indexes: Sequence[int]) -> list[str]:
    """The parameter names the trials' ``trial_start`` events carry as ``values``."""
    names: dict[str, None] = {}
    for i in indexes:
        start = next((e for e in view.events(i) if e.get("event") == "trial_start"), {})
        if isinstance(start.get("values"), dict):
            names.update(dict.fromkeys(str(k) for k in start["values"]))
    return list(names)


def _rebuilt_row(view: RunView, index: int, measures: Sequence[str]) -> dict[str, Any]:
    """A summary row from a trial's events (values, repeat, status, reason) and samples."""
    events = view.events(index)
    start = next((e for e in events if e.get("event") == "trial_start"), {})
    end = next((e for e in reversed(events) if e.get("event") == "trial_end"), None)
    if end is None:
        status, reason = "aborted", "the trial did not finish (no trial_end event)"
        view.note(f"trial {index} did not finish (no trial_end event): counted as aborted")
    else:
        status, reason = str(end.get("status")), str(end.get("reason") or "")
    raw_values, raw_drawn = start.get("values"), start.get("varied")
    values: dict[str, Any] = raw_values if isinstance(raw_values, dict) else {}
    row: dict[str, Any] = {
        "trial": index,
        "repeat": start.get("repeat", np.nan),
        "status": status,
        "reason": reason,
    }
    row.update({p: values.get(p, np.nan) for p in view.swept})
    if view.varied:
        drawn: dict[str, Any] = raw_drawn if isinstance(raw_drawn, dict) else {}
        row.update({p: drawn.get(p, np.nan) for p in view.varied}, sample=start.get("sample"))
    row.update(_recompute_measures(view, index, values, events, measures))
    return row


def _recompute_measures(
    view: RunView,
    index: int,
    values: Mapping[str, Any],
    events: list[dict[str, Any]],
    measures: Sequence[str],
) -> dict[str, float]:
    """The protocol's measures on one trial, via the package's evaluator; NaN where it cannot."""
    nan = dict.fromkeys(measures, math.nan)
    loaded = _loaded_protocol(view) if measures else None
    if loaded is None:
        return nan
    samples = view.samples(index)
    if samples is None:
        return nan
    try:
        from softgrip_lab.data.measures import evaluate_measures, run_d_bias

        protocol = loaded.resolve(dict(values))
        found = evaluate_measures(
            protocol.measures,
            samples,
            events,
            protocol.steps,  # type: ignore[attr-defined]
            run_d_bias(view.manifest, protocol),
            view.forces(index),
            params={**loaded.parameters, **values},
        )
    except Exception as exc:  # noqa: BLE001 - the report says why and goes on
        view.note(f"trial {index}: measures not recomputed ({type(exc).__name__}: {exc})")
        return nan
    return {m: float(found.get(m, math.nan)) for m in measures}


def _loaded_protocol(view: RunView) -> Any:
    """protocol.yaml validated by the package's loader, once per view; None (and a note) if it
    cannot be (missing, or e.g. a plugin step kind not installed here)."""
    if "loaded" not in view.cache:
        path = view.dir / "protocol.yaml"
        view.cache["loaded"] = None
        if path.is_file():
            try:
                from softgrip_lab.protocol.loader import load_protocol_text

                view.cache["loaded"] = load_protocol_text(
                    path.read_text(encoding="utf-8"), str(path)
                )
            except Exception as exc:  # noqa: BLE001
                view.note(
                    f"protocol.yaml does not load here ({type(exc).__name__}: {exc}): "
                    "measures of trials missing from summary.csv are not recomputed"
                )
    return view.cache["loaded"]


def _note_run_state(view: RunView) -> None:
    """Notes on an unfinished run and on trials that never started."""
    status = view.manifest.status
    if status == "running":
        view.note(
            "the manifest says 'running': the run was killed or is still going; "
            "this report covers what is on disk"
        )
    elif status == "aborted":
        view.note(f"the run was aborted: {view.manifest.reason or 'no reason recorded'}")
    expected = view.manifest.n_trials
    if expected is not None and len(view.summary) < expected:
        view.note(f"{len(view.summary)} of {expected} trials have data; the rest never started")
    elif not view.trial_indexes and view.summary.empty:
        view.note("no trial has data")


def _note_empty_measures(view: RunView) -> None:
    """A note per measure that has no value in some completed trials, with the first such
    trial's ``measure_warning`` reason (only those trials' events are read)."""
    done = view.completed
    for m in view.measures:
        empty = [int(t) for t in done.loc[done[m].isna(), "trial"]]
        if not empty:
            continue
        warned = next(
            (
                e
                for e in view.events(empty[0])
                if e.get("event") == "measure_warning" and e.get("measure") == m
            ),
            {},
        )
        why = f": {warned['reason']}" if warned.get("reason") else ""
        view.note(
            f"measure {m}: no value in {len(empty)} completed trial(s) "
            f"(first: trial {empty[0]}{why})"
        )
