"""The rows and columns of ``summary.csv``: one row per trial."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any


def summary_columns(
    swept: Iterable[str], measures: Iterable[str], varied: Iterable[str] = ()
) -> list[str]:
    """trial, repeat, each swept parameter, status, each measure, reason; with varied
    parameters (a ``vary:`` section) also ``sample`` after ``repeat`` and each varied parameter
    after the swept ones."""
    varied = list(varied)
    drawn = ["sample"] if varied else []
    return ["trial", "repeat", *drawn, *swept, *varied, "status", *measures, "reason"]


def summary_row(
    trial: int,
    repeat: Any,
    values: Mapping[str, Any],
    status: str,
    reason: str | None,
    measures: Mapping[str, float],
    varied: Mapping[str, float | None] | None = None,
    sample: int | None = None,
) -> dict[str, Any]:
    """One trial's row; a measure that could not be computed (NaN) is left empty.

    ``varied``: the values the trial ran with, per varied parameter; ``sample``: which draw.
    Both only for a protocol with a ``vary:`` section (the columns must then be there too).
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
    return row
