"""Report pages of a run with varied parameters: a sensitivity chart per measure, then the
spread and sensitivity tables (see :mod:`softgrip_lab.report.robustness` for the numbers)."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pandas as pd

from softgrip_lab.report import figures as F
from softgrip_lab.report import pages as P
from softgrip_lab.report.stats import RunView

_SPREAD = (
    "Spread per sweep point",
    [
        "Completed trials with a value; the 5th, 50th and 95th percentiles (numpy, linear",
        "interpolation) of what the varied parameters and the twin's own noise cause.",
    ],
)
_SENSITIVITY = (
    "Sensitivity to the varied parameters",
    [
        "rho: Spearman's rank correlation (pooled: ranks within each sweep point);",
        "prcc: partial rank correlation, controlling for the other varied parameters;",
        "p_value only where every trial has its own draw (else the trials are not",
        "independent). Over every sweep point; docs/robustness.md explains each number.",
    ],
)
_PER_POINT = ("Sensitivity per sweep point", ["The same numbers at each sweep point alone."])


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name) or "_"


def sensitivity_figure(frame: pd.DataFrame, measure: str) -> Any:
    """Horizontal bars of the pooled rho per varied parameter (largest |rho| on top), each sweep
    point's rho as a dot on its bar and the pooled partial rank correlation as a diamond."""
    from matplotlib.figure import Figure

    pooled = frame[(frame["scope"] == "pooled") & (frame["measure"] == measure)].copy()
    pooled["order"] = pooled["rho"].abs().fillna(-1.0)
    pooled = pooled.sort_values("order", kind="stable")
    fig = Figure(figsize=(F.FIT_SIZE[0], max(3.2, 1.9 + 0.42 * len(pooled))), layout="constrained")
    ax = fig.subplots()
    ys = np.arange(len(pooled))
    rho = pooled["rho"].to_numpy(dtype=float)
    ax.barh(
        ys,
        np.nan_to_num(rho),
        color=["#c0504d" if r < 0 else "#4a7fb5" for r in rho],
        height=0.6,
        label="ρ pooled (ranks within each sweep point)",
    )
    per_point = frame[(frame["scope"] == "point") & (frame["measure"] == measure)]
    for y, name in zip(ys, pooled["parameter"]):
        dots = per_point[per_point["parameter"] == name]["rho"].to_numpy(dtype=float)
        ax.plot(
            dots,
            np.full(dots.size, y),
            "o",
            ms=4,
            color="black",
            zorder=3,
            label="ρ per sweep point" if y == 0 and dots.size else None,
        )
    ax.plot(
        pooled["prcc"],
        ys,
        "D",
        ms=6,
        mfc="white",
        mec="black",
        zorder=4,
        label="partial rank correlation (pooled)",
    )
    ax.set_yticks(ys, list(pooled["parameter"]), fontsize=8)
    ax.axvline(0.0, color="0.3", lw=0.8)
    ax.set_xlim(-1.05, 1.05)
    ax.set_xlabel("rank correlation with the measure (–)")
    n = int(pooled["n"].max()) if len(pooled) else 0
    ax.set_title(
        f"Sensitivity of {measure} to the varied parameters\nSpearman ρ over {n} completed trials",
        fontsize=10.5,
    )
    ax.grid(True, axis="x", alpha=0.3)
    if len(pooled):
        fig.legend(loc="outside lower center", ncols=3, fontsize=8, frameon=False)
    return fig


def robustness_pages(
    view: RunView, spread: pd.DataFrame, sensitivity: pd.DataFrame
) -> list[tuple[Any, str | None]]:
    """(figure, PNG name or None) of the robustness pages, in order."""
    pages: list[tuple[Any, str | None]] = []
    if view.completed.empty:
        view.note("no completed trial: no spread or sensitivity pages")
        return pages
    for measure in view.measures:
        fig = sensitivity_figure(sensitivity, measure)
        pages.append((fig, f"sensitivity_{_safe(measure)}.png"))
    pooled = sensitivity[sensitivity["scope"] == "pooled"].drop(columns=["scope", *view.swept])
    per_point = sensitivity[sensitivity["scope"] == "point"].drop(columns=["scope"])
    tables = [(_SPREAD, spread), (_SENSITIVITY, pooled)]
    if len(per_point):
        tables.append((_PER_POINT, per_point))
    for (title, lines), frame in tables:
        page = P.TextPage(title)
        for line in lines:
            page.text(line, size=8.5, color="0.25")
        page.y += 0.1
        pages += [(f, None) for f in P.table_pages(title, frame, first=page, wrap=("parameter",))]
    return pages
