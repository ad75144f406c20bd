"""Evaluate a protocol's measures on one trial's data (samples and events), as written to disk."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from softgrip_lab.control.arx import ArxModel, fit_with_holdout
from softgrip_lab.core.columns import FORCE_SIGNALS
from softgrip_lab.data.manifest import RunManifest
from softgrip_lab.data.reduces import REDUCES, apply_reduce, argmax_t, at_max_of
from softgrip_lab.protocol.checks import window_warning
from softgrip_lab.protocol.derived import DerivedMeasure, derived_values
from softgrip_lab.protocol.events import event_time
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
        return hits[0] + bound.offset_s if hits else math.nan
    assert bound.event is not None  # the model's check: one of step, event, t_s
    at = event_time(events, bound.event, bound.finger, bound.to, bound.nth)
    return at + bound.offset_s if at is not None else math.nan


def reduce(values: np.ndarray, m: Measure, t: np.ndarray | None = None) -> float:
    """Reduce a window of samples to one number (NaN samples are ignored); ``t``: the window's
    trial times (s), which the reduces of :data:`~softgrip_lab.data.reduces.REDUCES` need."""
    if m.reduction in REDUCES:
        return _timed_reduce(values, m, t)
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


def _timed_reduce(values: np.ndarray, m: Measure, t: np.ndarray | None) -> float:
    """One of the reduces of issue 15 over the window (at_max_of: see :func:`at_peak_of`)."""
    if t is None or m.reduction == "at_max_of":
        raise ValueError(f"reduce {m.reduction!r} needs the window's times (and other signal)")
    options = {o: getattr(m, o) for o in REDUCES[m.reduction].options}
    if any(v is None for v in options.values()):
        return math.nan  # validation asks for the option; a model built by hand may lack it
    return apply_reduce(m.reduction, t, np.abs(values) if m.abs else values, **options)


def at_peak_of(
    y: tuple[np.ndarray, np.ndarray], other: tuple[np.ndarray, np.ndarray], same_base: bool
) -> float:
    """``at_max_of``: y's value when the other signal peaks, both as (times, values) windows.

    On one time base (both from samples.csv, or both from forces.csv) it is y at the peak's
    sample. Across the two (a tick column at a force's peak, or a force at a tick column's
    peak) it is y interpolated linearly at the peak's time between y's two samples around it:
    NaN if the peak lies outside y's window or a neighbour is NaN.
    """
    if same_base:
        return at_max_of(y[1], other[1])
    t_peak = argmax_t(*other)
    t, v = y
    if math.isnan(t_peak) or t.size == 0 or not t[0] <= t_peak <= t[-1]:
        return math.nan
    k = int(np.searchsorted(t, t_peak))
    if t[k] == t_peak:
        return float(v[k])
    return float(v[k - 1] + (v[k] - v[k - 1]) * (t_peak - t[k - 1]) / (t[k] - t[k - 1]))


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


@dataclass(frozen=True)
class _Tables:
    """A trial's two time bases: samples.csv (one row per tick) and forces.csv (the load cell's
    rate), which a force column reduces over when it has rows."""

    samples: pd.DataFrame
    forces: pd.DataFrame | None

    @classmethod
    def of(cls, samples: pd.DataFrame, forces: pd.DataFrame | None) -> _Tables:
        """The tables of a trial; forces.csv only when it has rows and a time column."""
        fast = forces if forces is not None and len(forces) and "t_s" in forces else None
        return cls(samples, fast)

    def on_forces(self, signal: str | None) -> bool:
        """Whether ``signal`` reduces over forces.csv."""
        return self.forces is not None and signal in FORCE_SIGNALS

    def times(self, signal: str | None) -> np.ndarray:
        """The trial times (s) of the table ``signal`` reduces over."""
        table = self.forces if self.on_forces(signal) else self.samples
        if table is None or not len(table):
            return np.empty(0)
        return table["t_s"].to_numpy(dtype=float)

    def window(self, signal: str, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(times, values) of ``signal`` within ``[lo, hi]``; None when its table lacks it."""
        table = self.forces if self.on_forces(signal) else self.samples
        if table is None or signal not in table:
            return None
        t = self.times(signal)
        inside = _window(t, lo, hi)
        values = pd.to_numeric(table[signal], errors="coerce").to_numpy(dtype=float)
        return t[inside], values[inside]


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
    tables = _Tables.of(samples, forces)
    t = tables.times(None)
    t_end = float(t[-1]) if t.size else 0.0
    for name, m in measures.items():
        if isinstance(m, DerivedMeasure):
            continue
        lo = bound_time(m.start, 0.0, events, steps)
        hi = bound_time(m.end, t_end, events, steps)
        # a force measure reduces over forces.csv: its windows are judged on that time base
        signal = None if isinstance(m, ArxMeasure) else m.signal
        why = window_warning(m, lo, hi, int(_window(tables.times(signal), lo, hi).sum()))
        if why is not None and warn is not None:
            warn(name, why)
        if math.isnan(lo) or math.isnan(hi):
            out[name] = math.nan
        elif isinstance(m, ArxMeasure):
            mask = _window(t, lo, hi)
            out[name] = identify_measure(m, samples[mask], d_bias_pct) if len(samples) else math.nan
        else:
            out[name] = _signal_measure(m, tables, lo, hi)
    derived = derived_values(measures, out, params or {})
    return {name: out[name] if name in out else derived[name] for name in measures}


def _signal_measure(m: Measure, tables: _Tables, lo: float, hi: float) -> float:
    """A measure of one column (and, for at_max_of, another) over the window ``[lo, hi]``."""
    window = tables.window(m.signal, lo, hi)
    if window is None:
        return math.nan
    t, values = window
    if m.reduction != "at_max_of":
        return reduce(values, m, t)
    other = tables.window(m.at_max_of, lo, hi) if m.at_max_of is not None else None
    if other is None:
        return math.nan
    same = tables.on_forces(m.signal) == tables.on_forces(m.at_max_of)
    return at_peak_of((t, np.abs(values) if m.abs else values), other, same)


def missed_bounds(
    measures: Mapping[str, Measure | ArxMeasure | DerivedMeasure],
    events: Sequence[Mapping[str, Any]],
    steps: Sequence[Any],
) -> str | None:
    """The summary's reason for a completed trial in which a measure's window bound (a step or
    an event) never happened: one ``measure NAME: why`` per measure, or None for none."""
    missed = []
    for name, m in measures.items():
        if isinstance(m, DerivedMeasure):  # no window: it is empty when its inputs are
            continue
        lo = bound_time(m.start, 0.0, events, steps)
        hi = bound_time(m.end, 0.0, events, steps)
        if math.isnan(lo) or math.isnan(hi):
            missed.append(f"measure {name}: {window_warning(m, lo, hi, 0)}")
    return "; ".join(missed) or None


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
