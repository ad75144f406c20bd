"""The rows and columns of ``summary.csv``: one row per trial."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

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
