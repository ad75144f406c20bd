"""The reduces of issue 15 (time of a peak, integral, step response, crossings), in pure numpy.

Conventions every reduce keeps, so that a protocol's author can predict each result:

- Input: ``t``, the window's trial times (s, increasing), and ``y``, its values (same length).
- NaN samples are ignored, as by the other reduces: a sample whose time or value is NaN is
  dropped first, and "the window" below means the samples that remain.
- No window raises: an empty window, a single sample, a flat signal or a level never crossed
  gives NaN, for the reason each function's docstring gives. Only arrays of different lengths
  (a caller's bug, not the data's) raise ``ValueError``.
- ``argmax_t``, ``argmin_t`` and ``crossing_t`` give trial times (the window's clock);
  ``rise_time`` and ``settling_time`` give durations.
- The step reduces (``rise_time``, ``settling_time``, ``overshoot_pct``) read the window as a
  step from its initial value y0 (its first sample) to its final value yf (its last sample),
  as ``control.step_info`` does for response data (its ``yfinal``: the last sample), but
  from y0 where step_info assumes a step from 0; with y0 = 0 the definitions are the same.
  Where step_info takes the first sample past a threshold, these interpolate linearly
  between the two samples around it, as ``crossing_t`` does (rise and settling times then
  do not move in steps of the sample period, 0.1 s at the controller's tick).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

#: The 10 % and 90 % of the step between which ``rise_time`` is measured (step_info's default).
RISE_LIMITS = (0.1, 0.9)


def _window(t: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
    """The window's samples with NaN time or value dropped, as float arrays."""
    t = np.asarray(t, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if t.shape != y.shape:
        raise ValueError(f"reduce: t has {t.size} samples and y {y.size}; they must match")
    keep = ~(np.isnan(t) | np.isnan(y))
    return t[keep], y[keep]


def argmax_t(t: Any, y: Any) -> float:
    """Trial time (s) of the window's maximum (first one); NaN for an empty window."""
    t, y = _window(t, y)
    return float(t[np.argmax(y)]) if y.size else math.nan


def argmin_t(t: Any, y: Any) -> float:
    """Trial time (s) of the window's minimum (first one); NaN for an empty window."""
    t, y = _window(t, y)
    return float(t[np.argmin(y)]) if y.size else math.nan


def at_max_of(y: Any, other: Any) -> float:
    """Value of ``y`` (its unit) at the sample where ``other`` peaks (first peak).

    The peak is taken over ``other``'s non-NaN samples; NaN when it has none, or when ``y``
    is NaN at that sample (its value there is unknown: a lower peak is not a stand-in).
    """
    y = np.asarray(y, dtype=float).ravel()
    other = np.asarray(other, dtype=float).ravel()
    if y.shape != other.shape:
        raise ValueError(f"at_max_of: y has {y.size} samples and other {other.size}; must match")
    known = np.flatnonzero(~np.isnan(other))
    if known.size == 0:
        return math.nan
    return float(y[known[np.argmax(other[known])]])


def integral(t: Any, y: Any) -> float:
    """Trapezoid integral over time (the signal's unit x s); NaN under two samples.

    Dropped NaN samples are bridged by the trapezoid of their neighbours. One sample spans no
    time, so it gives NaN rather than 0 (the window's duration is unknown from it).
    """
    t, y = _window(t, y)
    if y.size < 2:
        return math.nan
    # by hand: np.trapezoid is numpy >= 2 only, and the package allows numpy 1.26
    return float(np.sum(np.diff(t) * (y[1:] + y[:-1])) / 2.0)


def _step(y: np.ndarray) -> np.ndarray | None:
    """The window as a fraction of its step, 0 at y0 and 1 at yf; None without a step.

    None for fewer than two samples or yf == y0 (a flat signal, or one back where it began):
    a fraction of a zero step has no meaning.
    """
    if y.size < 2 or y[-1] == y[0]:
        return None
    # (y - y0) / (yf - y0): exactly 0 at the first sample and exactly 1 at the last
    z: np.ndarray = (y - y[0]) / (y[-1] - y[0])
    return z


def _first_reach(t: np.ndarray, z: np.ndarray, level: float) -> float:
    """First time ``z`` reaches ``level`` (from below), interpolated between two samples."""
    k = int(np.argmax(z >= level))  # exists: z ends at 1 >= level
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - z[k - 1]) * (t[k] - t[k - 1]) / (z[k] - z[k - 1]))


def rise_time(t: Any, y: Any) -> float:
    """Time (s) from 10 % to 90 % of the window's step y0 -> yf, first reach of each.

    NaN for fewer than two samples or a flat signal (no step). A reach is ``>=`` the level,
    as in step_info; a non-monotone signal counts its first reach.
    """
    t, y = _window(t, y)
    z = _step(y)
    if z is None:
        return math.nan
    lower, upper = RISE_LIMITS
    return _first_reach(t, z, upper) - _first_reach(t, z, lower)


def settling_time(t: Any, y: Any, band_pct: float) -> float:
    """Time (s) from the window's first sample after which y stays within ``band_pct`` %.

    The band is ``band_pct`` % of the step |yf - y0| around yf, step_info's
    ``SettlingTimeThreshold = band_pct / 100`` (which, from y0 = 0, is a band of |yf|; a band
    of the step still works when yf = 0, e.g. an error decaying to zero). A sample on the band's
    edge is outside, as in step_info. The exit is interpolated between the last sample outside
    and the next. Measured from the window's first sample, as step_info from T[0] = 0: a window
    opened at the step gives the settling time of the step. NaN for fewer than two samples, a
    flat signal, or ``band_pct <= 0`` (or NaN); 0 when a band over 100 % holds every sample.
    """
    t, y = _window(t, y)
    z = _step(y)
    if z is None or not band_pct > 0:
        return math.nan
    band = band_pct / 100.0
    outside = np.flatnonzero(np.abs(z - 1.0) >= band)
    if outside.size == 0:
        return 0.0
    k = int(outside[-1])  # < the last sample: z ends at 1, inside any band > 0
    edge = 1.0 + math.copysign(band, z[k] - 1.0)  # the band's edge on the side z leaves from
    exit_t = t[k] + (edge - z[k]) * (t[k + 1] - t[k]) / (z[k + 1] - z[k])
    return float(exit_t - t[0])


def overshoot_pct(t: Any, y: Any) -> float:
    """Overshoot (% of the step): how far the window's extreme passes yf, 0 if it never does.

    step_info's ``Overshoot``: 100 (max z - 1) with z the fraction of the step (the sampled
    peak, not interpolated). NaN for fewer than two samples or a flat signal (no step).
    """
    t, y = _window(t, y)
    z = _step(y)
    if z is None:
        return math.nan
    return 100.0 * (float(z.max()) - 1.0)  # >= 0: z ends at 1


def _sides(y: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the samples off ``level`` and their side of it (-1 below, +1 above)."""
    side = np.sign(y - level)
    off = np.flatnonzero(side != 0)
    return off, side[off]


def crossing_t(t: Any, y: Any, level: float) -> float:
    """Trial time (s) the signal first crosses ``level``, either way; NaN if it never does.

    A crossing goes from one side of the level to the other. Between two samples on either
    side, its time is interpolated linearly; when samples on the level lie between them, it is
    the first of those (touching counts when the signal goes on to the other side). Touching
    and turning back is no crossing, nor is a window that starts on the level and leaves it.
    NaN for an empty window, a single sample, no crossing, or a NaN level.
    """
    t, y = _window(t, y)
    if not math.isfinite(level):
        return math.nan
    off, side = _sides(y, level)
    change = np.flatnonzero(side[1:] != side[:-1])
    if change.size == 0:
        return math.nan
    i, j = int(off[change[0]]), int(off[change[0] + 1])
    if j > i + 1:
        return float(t[i + 1])
    return float(t[i] + (level - y[i]) * (t[j] - t[i]) / (y[j] - y[i]))


def count_crossings(t: Any, y: Any, level: float) -> float:
    """Number of crossings of ``level`` (a count): sign changes of y - level, either way.

    Samples exactly on the level are skipped (no hysteresis): -1, 0, 1 is one crossing and
    -1, 0, -1 none. NaN for an empty window or a NaN level; a single sample gives 0.
    """
    t, y = _window(t, y)
    if y.size == 0 or not math.isfinite(level):
        return math.nan
    _, side = _sides(y, level)
    return float(np.count_nonzero(side[1:] != side[:-1]))


@dataclass(frozen=True)
class ReduceSpec:
    """A reduce's function, the arguments it takes in order, and its result's unit."""

    fn: Callable[..., float]
    args: tuple[str, ...]
    """The function's parameters: ``t``, ``y`` (the window), ``other`` (another signal's
    window, for ``at_max_of: OTHER_SIGNAL``) and the Measure options (``band_pct``, ``level``)."""
    unit: str
    """``s`` (a time), ``signal`` (the signal's unit), ``signal*s``, ``%`` or ``count``."""

    @property
    def options(self) -> tuple[str, ...]:
        """The arguments a Measure must supply beyond the window's own ``t`` and ``y``."""
        return tuple(a for a in self.args if a not in ("t", "y"))


#: The contract's names (issue 15, section 2) for the later integration into the Measure model.
REDUCES: Mapping[str, ReduceSpec] = MappingProxyType(
    {
        "argmax_t": ReduceSpec(argmax_t, ("t", "y"), "s"),
        "argmin_t": ReduceSpec(argmin_t, ("t", "y"), "s"),
        "at_max_of": ReduceSpec(at_max_of, ("y", "other"), "signal"),
        "integral": ReduceSpec(integral, ("t", "y"), "signal*s"),
        "rise_time": ReduceSpec(rise_time, ("t", "y"), "s"),
        "settling_time": ReduceSpec(settling_time, ("t", "y", "band_pct"), "s"),
        "overshoot_pct": ReduceSpec(overshoot_pct, ("t", "y"), "%"),
        "crossing_t": ReduceSpec(crossing_t, ("t", "y", "level"), "s"),
        "count_crossings": ReduceSpec(count_crossings, ("t", "y", "level"), "count"),
    }
)


def apply_reduce(name: str, t: Any, y: Any, **options: Any) -> float:
    """Run the reduce ``name`` on a window, with the options its :data:`REDUCES` entry needs."""
    spec = REDUCES[name]
    missing = [o for o in spec.options if o not in options]
    if missing:
        raise ValueError(f"reduce {name!r}: missing option(s) {', '.join(missing)}")
    given = {"t": t, "y": y, **options}
    return spec.fn(*(given[a] for a in spec.args))
