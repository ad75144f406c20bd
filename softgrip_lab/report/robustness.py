"""Robustness tables of a run with a ``vary:`` section: spread.csv and sensitivity.csv.

* ``spread.csv``: per sweep point and measure, over the completed trials with a value, n, the
  mean and the 5th, 50th and 95th percentiles (numpy's default, linear interpolation). The
  spread is what the varied parameters and the twin's own per-trial noise cause together.
* ``sensitivity.csv``: Spearman's rank correlation rho of each varied parameter with each
  measure, per sweep point (``scope = point``, scipy.stats.spearmanr) and over the whole run
  (``scope = pooled``). The pooled rho correlates ranks taken *within* each sweep point, so
  that a swept parameter's own effect on the measure neither masks nor fakes a varied one; with
  one sweep point it is Spearman's rho itself. ``p_value`` (spearmanr's; pearsonr on the
  within-point ranks when pooled, approximate) is given only where every trial of the scope has
  its own draw: repeats of one draw, and common draws across sweep points, are not independent
  trials, and a p-value counting them as such would be too small.
  ``prcc`` is the partial rank correlation: rho between the residuals of the parameter's and
  the measure's ranks after a least-squares fit on the other varied parameters' ranks (Marino
  et al. 2008), so that a chance correlation between two draws in a finite sample does not lend
  one parameter the other's effect. It uses the trials with every value present.

Nothing here plots; it tolerates partial runs like :mod:`softgrip_lab.report.stats`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from softgrip_lab.report.stats import COMPLETED, _key, sweep_points

PERCENTILES: tuple[float, ...] = (5.0, 50.0, 95.0)
SPREAD_COLUMNS: tuple[str, ...] = ("measure", "n", "mean", "p5", "p50", "p95")
SENSITIVITY_COLUMNS: tuple[str, ...] = ("measure", "parameter", "n", "rho", "p_value", "prcc")


def _completed(summary: pd.DataFrame) -> pd.DataFrame:
    return summary[summary["status"] == COMPLETED] if not summary.empty else summary


def _point_keys(frame: pd.DataFrame, swept: Sequence[str]) -> list[tuple[Any, ...]]:
    """The sweep point of every row (``()`` for all when nothing is swept)."""
    if not swept:
        return [()] * len(frame)
    return [_key(r) for r in frame[list(swept)].itertuples(index=False, name=None)]


def _point_values(swept: Sequence[str], point: tuple[Any, ...]) -> dict[str, Any]:
    return {p: (math.nan if v == "<missing>" else v) for p, v in zip(swept, point)}


def _numbers(frame: pd.DataFrame, column: str) -> np.ndarray:
    return pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=float)


def spread_stats(values: np.ndarray) -> dict[str, float]:
    """n, mean and the 5th/50th/95th percentiles of the finite ``values`` (NaN when none)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if not v.size:
        return {"n": 0, "mean": math.nan, **{f"p{q:g}": math.nan for q in PERCENTILES}}
    qs = np.percentile(v, PERCENTILES)
    return {
        "n": int(v.size),
        "mean": float(v.mean()),
        **{f"p{q:g}": float(x) for q, x in zip(PERCENTILES, qs)},
    }


def spread_frame(
    summary: pd.DataFrame, swept: Sequence[str], measures: Sequence[str]
) -> pd.DataFrame:
    """spread.csv: per sweep point and measure, n, mean, p5, p50, p95 of completed trials."""
    columns = [*swept, *SPREAD_COLUMNS]
    done = _completed(summary)
    if done.empty or not measures:
        return pd.DataFrame(columns=columns)
    keys = _point_keys(done, swept)
    rows = []
    for point in sweep_points(summary, swept):
        here = np.array([k == point for k in keys], dtype=bool)
        for m in measures:
            rows.append(
                {
                    **_point_values(swept, point),
                    "measure": m,
                    **spread_stats(_numbers(done, m)[here]),
                }
            )
    return pd.DataFrame(rows, columns=columns)


def percentile_band(x: np.ndarray, y: np.ndarray) -> pd.DataFrame:
    """Per distinct finite x: mean, p5 and p95 of the finite y (the figure's band)."""
    frame = pd.DataFrame({"x": np.asarray(x, dtype=float), "y": np.asarray(y, dtype=float)})
    frame = frame[np.isfinite(frame["x"]) & np.isfinite(frame["y"])]
    rows = [
        {"x": float(xv), **spread_stats(g["y"].to_numpy())}
        for xv, g in frame.groupby("x", sort=True)
    ]
    return pd.DataFrame(rows, columns=["x", "n", "mean", "p5", "p50", "p95"])


def _finite_pairs(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    keep = np.isfinite(x) & np.isfinite(y)
    return x[keep], y[keep]


def _correlation(kind: str, x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """rho and p of finite pairs; NaN for fewer than 3 pairs or a constant side."""
    from scipy import stats as scipy_stats

    n = int(x.size)
    if n < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return {"n": n, "rho": math.nan, "p_value": math.nan}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a near-constant side warns; rho is still defined
        result = scipy_stats.spearmanr(x, y) if kind == "spearman" else scipy_stats.pearsonr(x, y)
    return {"n": n, "rho": float(result.statistic), "p_value": float(result.pvalue)}


def spearman(x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Spearman's rho (scipy.stats.spearmanr) and its p-value over the finite pairs."""
    return _correlation("spearman", *_finite_pairs(np.asarray(x, float), np.asarray(y, float)))


def within_point_ranks(values: np.ndarray, keys: Sequence[tuple[Any, ...]]) -> np.ndarray:
    """Ranks of the finite ``values`` within their sweep point, scaled to (0, 1); NaN elsewhere."""
    from scipy.stats import rankdata

    out = np.full(len(values), np.nan)
    for point in dict.fromkeys(keys):
        here = np.array([k == point for k in keys], dtype=bool) & np.isfinite(values)
        if here.any():
            out[here] = rankdata(values[here]) / (int(here.sum()) + 1)
    return out


def pooled_rank_correlation(
    x: np.ndarray, y: np.ndarray, keys: Sequence[tuple[Any, ...]]
) -> dict[str, float]:
    """rho over all points of ranks taken within each point (pairs with both values finite)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    both = np.isfinite(x) & np.isfinite(y)
    kept = [k for k, b in zip(keys, both) if b]
    rx, ry = within_point_ranks(x[both], kept), within_point_ranks(y[both], kept)
    return _correlation("pearson", rx, ry)


def partial_rank_correlations(ranks: np.ndarray, y: np.ndarray) -> np.ndarray:
    """PRCC of each column of ``ranks`` (n x k) with ``y`` (n ranks), controlling for the other
    columns; NaN where there are too few rows (n <= k + 2) or a residual is constant."""
    n, k = ranks.shape
    out = np.full(k, np.nan)
    if n <= k + 2:
        return out
    for j in range(k):
        others = np.column_stack([np.ones(n), np.delete(ranks, j, axis=1)])
        rx = ranks[:, j] - others @ np.linalg.lstsq(others, ranks[:, j], rcond=None)[0]
        ry = y - others @ np.linalg.lstsq(others, y, rcond=None)[0]
        if np.ptp(rx) > 1e-12 and np.ptp(ry) > 1e-12:
            out[j] = float(np.corrcoef(rx, ry)[0, 1])
    return out


def _prcc(
    done: pd.DataFrame,
    names: Sequence[str],
    measure: str,
    keys: Sequence[tuple[Any, ...]],
    here: np.ndarray,
) -> dict[str, float]:
    """PRCC per varied parameter over the rows ``here`` with every value finite."""
    table = np.column_stack([_numbers(done, c) for c in (*names, measure)])
    rows = here & np.isfinite(table).all(axis=1)
    kept = [k for k, r in zip(keys, rows) if r]
    ranks = np.column_stack([within_point_ranks(col, kept) for col in table[rows].T])
    return dict(zip(names, partial_rank_correlations(ranks[:, :-1], ranks[:, -1])))


def _scope_rows(
    done: pd.DataFrame,
    swept: Sequence[str],
    names: Sequence[str],
    measures: Sequence[str],
    keys: Sequence[tuple[Any, ...]],
    point: tuple[Any, ...] | None,
) -> list[dict[str, Any]]:
    """The rows of one scope: every point pooled (``point`` None), or one sweep point."""
    here = (
        np.ones(len(done), dtype=bool)
        if point is None
        else np.array([k == point for k in keys], dtype=bool)
    )
    head = (
        {"scope": "pooled", **dict.fromkeys(swept, math.nan)}
        if point is None
        else {"scope": "point", **_point_values(swept, point)}
    )
    rows = []
    independent = _own_draws(done, names, here)
    for m in measures:
        y, prcc = _numbers(done, m), _prcc(done, names, m, keys, here)
        for v in names:
            x = _numbers(done, v)
            rho = (
                pooled_rank_correlation(x, y, keys) if point is None else spearman(x[here], y[here])
            )
            if not independent:
                rho["p_value"] = math.nan
            rows.append({**head, "measure": m, "parameter": v, **rho, "prcc": prcc[v]})
    return rows


def _own_draws(done: pd.DataFrame, names: Sequence[str], here: np.ndarray) -> bool:
    """True if no two trials among ``here`` ran with the same drawn values."""
    drawn = done.loc[here, list(names)]
    return not drawn.duplicated().any()


def sensitivity_frame(
    summary: pd.DataFrame, swept: Sequence[str], varied: Sequence[str], measures: Sequence[str]
) -> pd.DataFrame:
    """sensitivity.csv: rho and PRCC of each varied parameter with each measure; the pooled
    rows first, then one block per sweep point (only when there are several)."""
    columns = ["scope", *swept, *SENSITIVITY_COLUMNS]
    done = _completed(summary)
    names = [v for v in varied if v in done]
    if done.empty or not measures or not names:
        return pd.DataFrame(columns=columns)
    keys = _point_keys(done, swept)
    points = sweep_points(summary, swept)
    rows = _scope_rows(done, swept, names, measures, keys, None)
    for point in points if len(points) > 1 else ():
        rows += _scope_rows(done, swept, names, measures, keys, point)
    return pd.DataFrame(rows, columns=columns)
