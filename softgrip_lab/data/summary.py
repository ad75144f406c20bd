"""The rows and columns of ``summary.csv``: one row per trial."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from softgrip_lab.core.userfile import read_user_text

SUMMARY_MAX_BYTES = 1 << 28
"""Largest summary.csv read back (bytes): far above the longest sweep allowed."""

EXPECT_COLUMN = "expect_failed"
"""The column naming a trial's measures outside their ``expect:`` bands (``;``-separated); only
a protocol with an ``expect:`` section has it."""


def summary_columns(
    swept: Iterable[str],
    measures: Iterable[str],
    varied: Iterable[str] = (),
    expect: bool = False,
) -> list[str]:
    """trial, repeat, each swept parameter, status, each measure, reason; with varied
    parameters (a ``vary:`` section) also ``sample`` after ``repeat`` and each varied parameter
    after the swept ones; with ``expect`` (an ``expect:`` section) ``expect_failed`` last."""
    varied = list(varied)
    drawn = ["sample"] if varied else []
    checked = [EXPECT_COLUMN] if expect else []
    return ["trial", "repeat", *drawn, *swept, *varied, "status", *measures, "reason", *checked]


def summary_row(
    trial: int,
    repeat: Any,
    values: Mapping[str, Any],
    status: str,
    reason: str | None,
    measures: Mapping[str, float],
    varied: Mapping[str, float | None] | None = None,
    sample: int | None = None,
    expect_failed: Sequence[str] | None = None,
) -> dict[str, Any]:
    """One trial's row; a measure that could not be computed (NaN) is left empty.

    ``varied``: the values the trial ran with, per varied parameter; ``sample``: which draw.
    Both only for a protocol with a ``vary:`` section (the columns must then be there too).
    ``expect_failed``: the measures outside their bands, only for a protocol with ``expect:``.
    """
    row: dict[str, Any] = {
        "trial": trial,
        "repeat": repeat,
        **values,
        "status": status,
        "reason": reason or "",
    }
    if varied:
        row.update(varied)
        row["sample"] = sample
    row.update({k: ("" if math.isnan(v) else v) for k, v in measures.items()})
    if expect_failed is not None:
        row[EXPECT_COLUMN] = ";".join(expect_failed)
    return row


def failed_names(cell: Any) -> list[str]:
    """The measure names an ``expect_failed`` cell holds (none for an empty or missing cell)."""
    if not isinstance(cell, str):
        return []
    return [name for name in cell.split(";") if name]


@dataclass(frozen=True)
class RecordedSummary:
    """summary.csv as the run wrote it, the rows as text: what ``--resume`` counts as done."""

    path: Path
    columns: list[str] | None = None
    """The header; None when the file is missing or empty."""
    rows: list[tuple[int, dict[str, Any]]] = field(default_factory=list)
    """``(line number, row)`` of each complete line, in file order (a ``None`` key or value:
    the line has more or fewer fields than the header)."""

    def by_trial(self) -> dict[int, dict[str, Any]]:
        """The rows whose ``trial`` is a number, by trial (the last one of a trial twice)."""
        return {int(r["trial"]): r for _, r in self.rows if str(r.get("trial", "")).isdigit()}


def read_recorded(run_dir: Path | str) -> RecordedSummary:
    """Read ``run_dir/summary.csv`` back as text (nothing is parsed, so a rewrite of the same
    rows is byte-identical); a last line a kill cut short is no row."""
    path = Path(run_dir) / "summary.csv"
    if not path.exists():
        return RecordedSummary(path)
    text = read_user_text(path, "summary table", max_bytes=SUMMARY_MAX_BYTES)
    text = text[: text.rfind("\n") + 1]  # a line cut by kill -9: that trial is not done
    reader = csv.DictReader(io.StringIO(text, newline=""))
    rows = list(enumerate(reader, start=2))
    columns = list(reader.fieldnames) if reader.fieldnames is not None else None
    return RecordedSummary(path, columns, rows)
