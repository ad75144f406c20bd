"""Evaluate a protocol's measures on one trial's data (samples and events), as written to disk."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from softgrip_lab.control.arx import ArxModel, fit_with_holdout
from softgrip_lab.core.columns import FORCE_SIGNALS
from softgrip_lab.data.manifest import RunManifest
from softgrip_lab.protocol.checks import window_warning
from softgrip_lab.protocol.derived import DerivedMeasure, derived_values
from softgrip_lab.protocol.models import ArxMeasure, Measure, WindowBound

#: Fewer open-loop ticks than this give no model (10 s at Ts = 0.1 s): a measure is NaN,
#: ``sglab identify`` skips the finger.
MIN_IDENTIFY_SAMPLES = 100


def _step_index(steps: Sequence[Any], ref: str) -> int | None:
    """Index of the step with id ``ref``, else of the first step of kind ``ref``."""
    for i, s in enumerate(steps):
        if s.id == ref:
            return i
    for i, s in enumerate(steps):
        if s.kind == ref:
            return i
    return None


def bound_time(
    bound: WindowBound | None,
    default: float,
    events: Sequence[Mapping[str, Any]],
    steps: Sequence[Any],
) -> float:
    """The trial time (s) a window bound denotes; NaN when its step or event never happened."""
    if bound is None:
        return default
    if bound.t_s is not None:
        return bound.t_s + bound.offset_s
    if bound.step is not None:
        ref = bound.step if bound.cycle is None else f"{bound.step}.{bound.cycle}"  # repeat: ids
        index = _step_index(steps, ref)
        wanted = "step_start" if bound.edge == "start" else "step_end"
        hits = [e["t_s"] for e in events if e.get("event") == wanted and e.get("index") == index]
    else:
        hits = [
            e["t_s"]
            for e in events
            if e.get("event") == "contact" and e.get("finger") == bound.finger
        ]
    return hits[0] + bound.offset_s if hits else math.nan


def reduce(values: np.ndarray, m: Measure) -> float:
    """Reduce a window of samples to one number (NaN samples are ignored)."""
    v = values[~np.isnan(values)]
    if m.abs or m.reduce == "max_abs":
        v = np.abs(v)
    if v.size == 0:
        return math.nan
    match m.reduce:
        case "max" | "max_abs":
            return float(v.max())
        case "min":
            return float(v.min())
        case "mean":
            return float(v.mean())
        case "std":
            return float(v.std(ddof=1)) if v.size > 1 else math.nan
        case "first":
            return float(v[0])
        case "last":
            return float(v[-1])
        case "delta":
            return float(v[-1] - v[0])
        case "percentile":
            return float(np.percentile(v, m.q if m.q is not None else 50.0))
    raise ValueError(f"unknown reduction {m.reduce!r}")  # pragma: no cover - Literal guards this


def open_loop_data(samples: pd.DataFrame, finger: str) -> tuple[np.ndarray, np.ndarray]:
    """Duty and bending of the finger's open-loop ticks (one contiguous prbs block per step)."""
    rows = samples[samples[f"{finger}_mode"] == "open"]
    return rows[f"{finger}_duty_pct"].to_numpy(float), rows[f"{finger}_y_deg"].to_numpy(float)


def identify_measure(m: ArxMeasure, window: pd.DataFrame, d_bias_pct: float) -> float:
    """One number of the ARX model identified from the finger's open-loop ticks in the window;
    NaN with too few of them (an identification needs several periods of excitation)."""
    u, y = open_loop_data(window, m.finger)
    if len(u) < MIN_IDENTIFY_SAMPLES:
        return math.nan
    Ts = float(np.median(np.diff(window["t_s"].to_numpy(float))))  # the tick period
    dz = m.dead_zone_pct if m.dead_zone_pct is not None else d_bias_pct
    model, fit = fit_with_holdout(u, y, dz, Ts, m.holdout, m.na, m.nb, m.nk)
    return arx_output(model, m.output, fit)


def arx_output(model: ArxModel, output: str, fit_pct: float) -> float:
    """The named number of an identified model (``fit_pct``: its fit on the held-out data)."""
    if output == "fit_pct":
        return fit_pct
    if output == "dc_gain":
        return model.dc_gain
    if output == "max_pole":
        return float(np.max(np.abs(model.poles)))
    coefs = {f"a{i}": c for i, c in enumerate(model.a[1:], start=1)}
    coefs.update({f"b{i}": c for i, c in enumerate(model.b, start=1)})
    return float(coefs.get(output, math.nan))


def run_d_bias(manifest: RunManifest, protocol: Any) -> float:
    """The d_bias_pct a recorded trial ran with: the protocol's override, else the rig's."""
    own = protocol.controller.d_bias_pct
    return float(own if own is not None else manifest.rig.controller.d_bias_pct)


def evaluate_measures(
    measures: Mapping[str, Measure | ArxMeasure | DerivedMeasure],
    samples: pd.DataFrame,
    events: Sequence[Mapping[str, Any]],
    steps: Sequence[Any],
    d_bias_pct: float = 20.0,
    forces: pd.DataFrame | None = None,
    warn: Callable[[str, str], None] | None = None,
    params: Mapping[str, Any] | None = None,
) -> dict[str, float]:
    """Every measure of a trial, by name; NaN where the window is empty or never happened.

    ``d_bias_pct``: the controller's dead-zone compensation, the default dead zone of an
    identification measure. ``forces``: the trial's forces.csv; a measure of a force column
    (Fx_N, Fy_N, Fz_N, F_N) reduces over it, within the same window, when it has rows
    (samples.csv keeps the once-per-tick value the controller saw). ``warn(name, why)`` is
    told of each window that holds no samples. ``params``: the trial's parameters, which
    derived measures may read (they are computed last, from the others).
    """
    out: dict[str, float] = {}
    t = samples["t_s"].to_numpy(dtype=float) if len(samples) else np.empty(0)
    t_end = float(t[-1]) if t.size else 0.0
    fast = forces if forces is not None and len(forces) and "t_s" in forces else None
    t_fast = fast["t_s"].to_numpy(dtype=float) if fast is not None else np.empty(0)
    for name, m in measures.items():
        if isinstance(m, DerivedMeasure):
            continue
        lo = bound_time(m.start, 0.0, events, steps)
        hi = bound_time(m.end, t_end, events, steps)
        # a force measure reduces over forces.csv: its windows are judged on that time base
        on_forces = fast is not None and not isinstance(m, ArxMeasure) and m.signal in FORCE_SIGNALS
        table, times = (fast, t_fast) if on_forces and fast is not None else (samples, t)
        why = window_warning(m, lo, hi, int(_window(times, lo, hi).sum()))
        if why is not None and warn is not None:
            warn(name, why)
        if math.isnan(lo) or math.isnan(hi):
            out[name] = math.nan
            continue
        if isinstance(m, ArxMeasure):
            mask = _window(t, lo, hi)
            out[name] = identify_measure(m, samples[mask], d_bias_pct) if len(samples) else math.nan
            continue
        if m.signal not in table:
            out[name] = math.nan
            continue
        values = pd.to_numeric(table[m.signal], errors="coerce").to_numpy(dtype=float)
        out[name] = reduce(values[_window(times, lo, hi)], m)
    derived = derived_values(measures, out, params or {})
    return {name: out[name] if name in out else derived[name] for name in measures}


def _window(t: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The rows whose time lies in ``[lo, hi]`` (1 ns of slack for float time stamps)."""
    return (t >= lo - 1e-9) & (t <= hi + 1e-9)


def event_appender(events_path: str | Path, t_s: float) -> Callable[[str, str], None]:
    """A ``warn`` for :func:`evaluate_measures` that appends a ``measure_warning`` event at
    trial time ``t_s`` to a finished trial's ``events.jsonl``."""

    def warn(name: str, why: str) -> None:
        record = {"t_s": t_s, "event": "measure_warning", "measure": name, "reason": why}
        with open(events_path, "a", encoding="utf-8") as f:
            f.write(json.dumps(record, ensure_ascii=False) + "\n")

    return warn
