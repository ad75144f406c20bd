"""Failed expectations in a trial's ``events.jsonl``: what summary.csv's ``expect_failed``
names, with the value and the bound, for ``sglab run``'s message, ``sglab check`` and the report.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from softgrip_lab.data.reader import read_csv_tolerant, read_jsonl_tolerant
from softgrip_lab.data.summary import EXPECT_COLUMN, failed_names
from softgrip_lab.data.writer import trial_dir
from softgrip_lab.protocol.expectations import ExpectFailure

EVENT = "expect_failed"


def record_expect_failures(
    events_path: str | Path, t_s: float, failures: Sequence[ExpectFailure]
) -> None:
    """Append one ``expect_failed`` event per failure, at trial time ``t_s`` (the trial's end)."""
    with open(events_path, "a", encoding="utf-8") as f:
        for fail in failures:
            value = None if math.isnan(fail.value) else fail.value
            record = {
                "t_s": t_s,
                "event": EVENT,
                "measure": fail.measure,
                "value": value,
                "bound": fail.bound,
            }
            f.write(json.dumps(record, ensure_ascii=False) + "\n")


@dataclass(frozen=True)
class TrialExpectFailure:
    """A failed expectation of one trial of a run, as its summary row and events say."""

    trial: int
    values: dict[str, Any]
    failure: ExpectFailure

    def __str__(self) -> str:
        where = " ".join(f"{k}={v}" for k, v in self.values.items())
        return f"trial {self.trial}{f' ({where})' if where else ''}: {self.failure}"


def _value(cell: Any) -> float:
    number = pd.to_numeric(cell, errors="coerce")
    return float(number) if pd.notna(number) else math.nan


def run_expect_failures(
    summary: pd.DataFrame,
    swept: Sequence[str],
    events_of: Callable[[int], Sequence[Mapping[str, Any]]],
) -> list[TrialExpectFailure]:
    """Every failed expectation of a run, trial by trial: the names from summary.csv, the bound
    from the trial's ``expect_failed`` events ("?" where they are missing)."""
    if summary.empty or EXPECT_COLUMN not in summary:
        return []
    out = []
    for _, row in summary.iterrows():
        names = failed_names(row[EXPECT_COLUMN])
        if not names:
            continue
        trial = int(row["trial"])
        bounds = {
            e.get("measure"): e.get("bound") for e in events_of(trial) if e.get("event") == EVENT
        }
        values = {k: row[k] for k in swept if k in row}
        for name in names:
            value = _value(row[name]) if name in row else math.nan
            fail = ExpectFailure(name, value, str(bounds.get(name) or "?"))
            out.append(TrialExpectFailure(trial, values, fail))
    return out


def expect_failures_in(run_dir: str | Path) -> list[TrialExpectFailure]:
    """The failed expectations of a run directory, from its summary.csv, manifest and events."""
    run = Path(run_dir)
    try:
        manifest = json.loads((run / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        manifest = {}
    swept = manifest.get("swept") if isinstance(manifest, dict) else None
    return run_expect_failures(
        read_csv_tolerant(run / "summary.csv"),
        [str(s) for s in swept] if isinstance(swept, list) else [],
        lambda i: read_jsonl_tolerant(trial_dir(run, i) / "events.jsonl"),
    )
