"""Report numbers from a run directory alone: stats.csv, fits.csv, timelines, the CDF data.

Nothing here plots. The run view (:mod:`softgrip_lab.report.view`) has already turned whatever
is missing into notes.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from softgrip_lab.control.paper import PAPER_E_TR_DEG

# re-exported: report code reads a run through this module
from softgrip_lab.core.names import FINGERS
from softgrip_lab.data.manifest import FingerRecord
from softgrip_lab.report.view import COMPLETED, RunView, is_missing, load_view  # noqa: F401

DEFAULT_E_TR_DEG: dict[str, float] = dict(PAPER_E_TR_DEG.items())
"""The rig defaults of the contact thresholds (the paper's 80th percentiles of |e_t|)."""
STAT_COLUMNS: tuple[str, ...] = ("measure", "n", "mean", "std", "min", "max", "n_failed")
FIT_COLUMNS: tuple[str, ...] = ("measure", "parameter", "slope", "intercept", "r2", "n")
_REF = re.compile(r"\$\{\s*([A-Za-z_][A-Za-z0-9_]*)\s*\}")
_WHOLE_REF = re.compile(r"^\$\{\s*([A-Za-z_][A-Za-z0-9_]*)\s*\}$")
#: Step kinds that give a finger a new reference (ending a triangle started before them).
_REFERENCE_KINDS = frozenset({"ramp", "move_to", "triangle", "release"})


# -- tables ----------------------------------------------------------------------------------


def sweep_points(summary: pd.DataFrame, swept: Sequence[str]) -> list[tuple[Any, ...]]:
    """The distinct sweep points in order of first appearance (the protocol's grid order)."""
    if not swept:
        return [()]
    keys = [_key(row) for row in summary[list(swept)].itertuples(index=False, name=None)]
    return list(dict.fromkeys(keys)) or []


def _key(values: Iterable[Any]) -> tuple[Any, ...]:
    """A hashable point key in which every NaN compares equal."""
    return tuple("<missing>" if is_missing(v) else v for v in values)


def stats_frame(
    summary: pd.DataFrame, swept: Sequence[str], measures: Sequence[str]
) -> pd.DataFrame:
    """stats.csv: per sweep point and measure, n/mean/std/min/max of completed trials, n_failed.

    ``n`` counts the completed trials whose value is finite; ``std`` has ddof = 1 (NaN for
    n < 2); ``n_failed`` counts the point's trials whose status is not ``completed``.
    """
    columns = [*swept, *STAT_COLUMNS]
    if summary.empty or not measures:
        return pd.DataFrame(columns=columns)
    keys = (
        [_key(r) for r in summary[list(swept)].itertuples(index=False, name=None)]
        if swept
        else [()] * len(summary)
    )
    ok = (summary["status"] == COMPLETED).to_numpy()
    rows = []
    for point in dict.fromkeys(keys):
        here = np.array([k == point for k in keys])
        n_failed = int((here & ~ok).sum())
        for m in measures:
            v = pd.to_numeric(summary[m], errors="coerce").to_numpy(dtype=float)[here & ok]
            v = v[np.isfinite(v)]
            n = int(v.size)
            rows.append(
                {
                    **{p: (math.nan if x == "<missing>" else x) for p, x in zip(swept, point)},
                    "measure": m,
                    "n": n,
                    "mean": float(v.mean()) if n else math.nan,
                    "std": float(v.std(ddof=1)) if n >= 2 else math.nan,
                    "min": float(v.min()) if n else math.nan,
                    "max": float(v.max()) if n else math.nan,
                    "n_failed": n_failed,
                }
            )
    return pd.DataFrame(rows, columns=columns)


def numeric_parameters(summary: pd.DataFrame, swept: Sequence[str]) -> list[str]:
    """The swept parameters whose every present value is a number."""
    out = []
    for p in swept:
        if p not in summary:
            continue
        col = summary[p]
        present = col[col.notna()]
        if len(present) and pd.to_numeric(present, errors="coerce").notna().all():
            out.append(p)
    return out


def linear_fit(x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Least-squares line y = slope x + intercept over finite pairs; R^2 = 1 - SS_res / SS_tot.

    slope/intercept are NaN for fewer than 2 points or a constant x; r2 is NaN when y is
    constant as well (nothing to explain).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    n = int(x.size)
    out = {"slope": math.nan, "intercept": math.nan, "r2": math.nan, "n": n}
    if n < 2:
        return out
    dx = x - x.mean()
    sxx = float(dx @ dx)
    if sxx == 0.0:
        return out
    slope = float(dx @ (y - y.mean())) / sxx
    intercept = float(y.mean() - slope * x.mean())
    res = y - (slope * x + intercept)
    ss_tot = float(((y - y.mean()) ** 2).sum())
    out.update(
        slope=slope,
        intercept=intercept,
        r2=(1.0 - float(res @ res) / ss_tot) if ss_tot > 0 else math.nan,
    )
    return out


def fits_frame(
    summary: pd.DataFrame, swept: Sequence[str], measures: Sequence[str]
) -> pd.DataFrame:
    """fits.csv: a least-squares line of each measure against each numeric swept parameter,
    over the completed trials with finite values (other swept parameters pooled)."""
    rows = []
    done = summary[summary["status"] == COMPLETED] if not summary.empty else summary
    for m in measures:
        for p in numeric_parameters(summary, swept):
            x = pd.to_numeric(done[p], errors="coerce").to_numpy(dtype=float)
            y = pd.to_numeric(done[m], errors="coerce").to_numpy(dtype=float)
            rows.append({"measure": m, "parameter": p, **linear_fit(x, y)})
    return pd.DataFrame(rows, columns=list(FIT_COLUMNS))


def failed_trials(summary: pd.DataFrame, swept: Sequence[str]) -> pd.DataFrame:
    """The trials whose status is not ``completed``: trial, swept values, status, reason."""
    cols = ["trial", *swept, "status", "reason"]
    if summary.empty:
        return pd.DataFrame(columns=cols)
    return summary.loc[summary["status"] != COMPLETED, cols].reset_index(drop=True)


def representative_trial(view: RunView) -> tuple[int | None, str]:
    """(trial, why): the first completed trial at the sweep point with the largest value of the
    first swept parameter (last point if it is not numeric), else the first trial with data."""
    done = view.completed
    swept = view.swept
    if not done.empty:
        if swept:
            first = swept[0]
            values = pd.to_numeric(done[first], errors="coerce")
            if values.notna().any() and first in numeric_parameters(view.summary, swept):
                pick = done[values == values.max()]
                label = f"largest {first} = {_fmt(values.max())}"
            else:
                last = sweep_points(done, swept)[-1]
                pick = done[
                    [_key(r) == last for r in done[list(swept)].itertuples(index=False, name=None)]
                ]
                label = "last sweep point"
            for index in pick["trial"]:
                if int(index) in view.trial_indexes:
                    return int(index), f"first completed trial at the {label}"
        else:
            for index in done["trial"]:
                if int(index) in view.trial_indexes:
                    return int(index), "first completed trial"
    if 0 in view.trial_indexes:
        return 0, "trial 0 (no completed trial)"
    if view.trial_indexes:
        return view.trial_indexes[0], "first trial on disk (no completed trial)"
    return None, "no trial has data"


def _fmt(value: Any) -> str:
    """A compact number for titles and labels."""
    try:
        return f"{float(value):g}"
    except (TypeError, ValueError):
        return str(value)


# -- one trial's timeline --------------------------------------------------------------------


@dataclass
class Timeline:
    """Event times of one trial the time-series figure marks."""

    contacts: list[tuple[str, float]] = field(default_factory=list)
    pull: tuple[float, float] | None = None
    pull_complete: bool = True


def trial_timeline(events: Sequence[Mapping[str, Any]], t_last: float) -> Timeline:
    """Contact detections per finger and the first pull step's window (to ``t_last`` if cut)."""
    out = Timeline()
    for e in events:
        if e.get("event") == "contact" and isinstance(e.get("t_s"), (int, float)):
            out.contacts.append((str(e.get("finger")), float(e["t_s"])))
    start = next(
        (e for e in events if e.get("event") == "step_start" and e.get("kind") == "pull"), None
    )
    if start is not None:
        end = next(
            (
                e
                for e in events
                if e.get("event") == "step_end" and e.get("index") == start.get("index")
            ),
            None,
        )
        t0 = float(start["t_s"])
        if end is None:
            out.pull, out.pull_complete = (t0, max(t0, t_last)), False
        else:
            out.pull = (t0, float(end["t_s"]))
    return out


# -- triangle tracking errors (CDF page) -----------------------------------------------------


def has_triangle(view: RunView) -> bool:
    """True if the protocol has a ``triangle`` step."""
    return any(s.get("kind") == "triangle" for s in view.protocol_steps)


def _resolve(node: Any, values: Mapping[str, Any]) -> Any:
    """Substitute ``${name}`` in raw protocol data (unknown names stay as they are)."""
    if isinstance(node, dict):
        return {k: _resolve(v, values) for k, v in node.items()}
    if isinstance(node, list):
        return [_resolve(v, values) for v in node]
    if not isinstance(node, str) or "${" not in node:
        return node
    whole = _WHOLE_REF.match(node)
    if whole:
        return values.get(whole.group(1), node)
    return _REF.sub(lambda m: str(values.get(m.group(1), m.group(0))), node)


def _fingers_of(selection: Any) -> list[str]:
    """F1 | F2 | both -> the finger names."""
    return list(FINGERS) if selection == "both" else [str(selection)]


def triangle_windows(
    steps: Sequence[Mapping[str, Any]], events: Sequence[Mapping[str, Any]], t_last: float
) -> dict[str, list[tuple[float, float]]]:
    """Per finger, the time windows its triangle references were active in one trial.

    A triangle runs from its step start + delay_s for cycles * period_s, cut short by the next
    step giving the same finger a new reference (ramp, move_to, triangle, release) and by the
    data end.
    """
    starts: dict[int, float] = {}
    for e in events:
        if e.get("event") == "step_start" and isinstance(e.get("index"), int):
            starts.setdefault(int(e["index"]), float(e["t_s"]))
    out: dict[str, list[tuple[float, float]]] = {f: [] for f in FINGERS}
    for i, step in enumerate(steps):
        if step.get("kind") != "triangle" or i not in starts:
            continue
        try:
            delay = float(step.get("delay_s", 0) or 0)
            period = float(step["period_s"])
            cycles = int(step.get("cycles", 1))
        except (KeyError, TypeError, ValueError):
            continue
        t0 = starts[i] + delay
        for f in _fingers_of(step.get("finger")):
            if f not in out:
                continue
            t1 = min(t0 + period * cycles, t_last)
            for j in range(i + 1, len(steps)):
                later = steps[j]
                if (
                    j in starts
                    and later.get("kind") in _REFERENCE_KINDS
                    and f in _fingers_of(later.get("finger"))
                ):
                    t1 = min(t1, starts[j])
                    break
            if t1 > t0:
                out[f].append((t0, t1))
    return out


def triangle_abs_errors(view: RunView) -> dict[str, np.ndarray]:
    """|e_t| (deg) per finger inside the triangle windows of every completed trial, in tracking
    mode only (a finger that made contact is no longer tracking)."""
    params = (view.protocol or {}).get("parameters")
    params = params if isinstance(params, dict) else {}
    pieces: dict[str, list[np.ndarray]] = {f: [] for f in FINGERS}
    for index in view.completed["trial"]:
        index = int(index)
        if index not in view.trial_indexes:
            continue
        samples = view.samples(index)
        if samples is None:
            continue
        events = view.events(index)
        start = next((e for e in events if e.get("event") == "trial_start"), {})
        values = {**params, **(start.get("values") or {})}
        steps = [_resolve(s, values) for s in view.protocol_steps]
        t = pd.to_numeric(samples["t_s"], errors="coerce").to_numpy(dtype=float)
        windows = triangle_windows(steps, events, float(np.nanmax(t)) + 1e-9)
        for f, spans in windows.items():
            col = f"{f}_error_deg"
            if col not in samples or not spans:
                continue
            e = pd.to_numeric(samples[col], errors="coerce").to_numpy(dtype=float)
            mode = samples.get(f"{f}_mode")
            tracking = (mode.astype(str).to_numpy() == "tracking") if mode is not None else True
            inside = np.zeros(t.size, dtype=bool)
            for a, b in spans:
                inside |= (t >= a - 1e-9) & (t < b - 1e-9)
            keep = inside & tracking & np.isfinite(e)
            pieces[f].append(np.abs(e[keep]))
    return {f: np.concatenate(p) if p else np.empty(0) for f, p in pieces.items()}


def _manifest_thresholds(fingers: Mapping[str, FingerRecord] | None) -> dict[str, Any]:
    """The ``{finger: {e_tr_deg}}`` a manifest recorded, shaped as a protocol's ``fingers:``."""
    return {f: {"e_tr_deg": r.e_tr_deg} for f, r in (fingers or {}).items()}


def contact_thresholds(view: RunView) -> tuple[dict[str, float], dict[str, str]]:
    """The configured e_tr (deg) per finger and where each came from.

    In order: the manifest's ``fingers: {F1: {e_tr_deg}}`` (the values the run used), the
    protocol's ``fingers:`` section, the rig defaults 3.88 / 4.71 deg.
    """
    values: dict[str, float] = {}
    source: dict[str, str] = {}
    candidates = [
        ("manifest", _manifest_thresholds(view.manifest.fingers)),
        ("manifest rig", _manifest_thresholds(view.manifest.rig.fingers)),
        ("protocol", (view.protocol or {}).get("fingers")),
    ]
    for f in FINGERS:
        for name, section in candidates:
            entry = section.get(f) if isinstance(section, dict) else None
            value = entry.get("e_tr_deg") if isinstance(entry, dict) else None
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                values[f], source[f] = float(value), name
                break
        else:
            values[f], source[f] = DEFAULT_E_TR_DEG[f], "rig default"
    return values, source
