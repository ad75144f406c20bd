"""The report's page of failed expectations: trial, swept values, measure, value and bound."""

from __future__ import annotations

import math

import pandas as pd

from softgrip_lab.data.expect_events import run_expect_failures
from softgrip_lab.data.summary import EXPECT_COLUMN
from softgrip_lab.report import pages as P
from softgrip_lab.report.view import RunView


def expect_frame(view: RunView) -> pd.DataFrame:
    """One row per failed expectation of the run (trial, swept values, measure, value, bound)."""
    failures = run_expect_failures(view.summary, view.swept, view.events)
    rows = [
        {
            "trial": f.trial,
            **f.values,
            "measure": f.failure.measure,
            "value": "empty" if math.isnan(f.failure.value) else f"{f.failure.value:.6g}",
            "expected": f.failure.bound,
        }
        for f in failures
    ]
    return pd.DataFrame(rows, columns=["trial", *view.swept, "measure", "value", "expected"])


def expect_pages(view: RunView) -> list[object]:
    """The figures of the failed-expectations table; none for a run without ``expect:``."""
    if EXPECT_COLUMN not in view.summary:
        return []
    frame = expect_frame(view)
    page = P.TextPage("Failed expectations")
    if frame.empty:
        page.text("Every completed trial met its expectations.", size=10)
        return [page.fig]
    n = frame["trial"].nunique()
    page.text(f"{len(frame)} expectation(s) failed in {n} trial(s).", size=10, color="#a03000")
    page.y += 0.05
    return list(P.table_pages("Failed expectations", frame, first=page, wrap=("expected",)))
