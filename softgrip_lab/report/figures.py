"""Report figures in the style of the paper's Figs. 3-9; every function takes values, not paths.

Each function returns a :class:`matplotlib.figure.Figure` made without pyplot (no display, no
global state); the caller saves it. :func:`use_agg` is called by the report entry point.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
import pandas as pd

from softgrip_lab.core.units import unit_of_name

A4_PORTRAIT = (8.27, 11.69)
FIT_SIZE = (8.27, 5.8)
COLORS = {
    "F1_ref": "#1a9e1a",  # green, as the paper's R_1^ref
    "F2_ref": "#d020d0",  # magenta, as the paper's R_2^ref
    "F1": "#d62728",  # red: y_1, e_1, d_1, F1 contact
    "F2": "#1f5fd6",  # blue: y_2, e_2, d_2, F2 contact
}
_SYMBOLS = {"mu": "μ"}


def use_agg() -> None:
    """Select the non-interactive Agg backend (no display needed) unless pyplot is already in
    use: switching then would close an interactive session's figures. The report itself never
    needs a backend: its figures are :class:`~matplotlib.figure.Figure` objects, not pyplot's."""
    import sys

    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")


def new_figure(
    figsize: tuple[float, float], layout: Literal["constrained", "tight"] | None = "constrained"
) -> Any:
    """A figure outside pyplot (no global state, nothing to close, no display)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout=layout)


def wrap_text(text: str, width: int) -> list[str]:
    """Wrap one cell's text to ``width`` characters (at least one line)."""
    return textwrap.wrap(str(text), width=width, break_long_words=True, break_on_hyphens=False) or [
        ""
    ]


def _cmap(name: str) -> Any:
    """A registered colormap."""
    import matplotlib

    return matplotlib.colormaps[name]


def unit_of(name: str) -> str:
    """The unit a name's suffix declares (``peak_pullout_N`` -> N); '–' for none."""
    return unit_of_name(name) or "–"


def axis_label(name: str) -> str:
    """An axis label with its unit, e.g. ``peak_pullout_N (N)`` or ``μ (–)``."""
    return f"{_SYMBOLS.get(name, name)} ({unit_of(name)})"


def fmt_number(value: Any, digits: int = 4) -> str:
    """Numbers with ``digits`` significant digits, NaN/None as '–', anything else as text."""
    if value is None:
        return "–"
    if isinstance(value, (bool, np.bool_)):
        return str(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        if math.isnan(value):
            return "–"
        return f"{value:.{digits}g}"
    return str(value)


# -- measure vs. parameter (paper Figs. 7 and 9) ----------------------------------------------


def fit_figure(
    points: pd.DataFrame,
    means: pd.DataFrame,
    fit: Mapping[str, float],
    parameter: str,
    measure: str,
    title: str,
    note: str = "",
    categories: Sequence[str] | None = None,
    band: pd.DataFrame | None = None,
) -> Any:
    """Every trial a colored circle, the mean per value a black dot, the dashed best-fit line.

    ``points`` has columns x, y and group (the colour: the x value itself when nothing else
    is swept, else the other swept parameters); ``means`` has x and mean; ``fit`` has slope,
    intercept, r2 and n (NaN slope: no line). ``categories``: x holds the positions of these
    labels (a non-numeric parameter). ``band`` (x, p5, p95): the spread the varied parameters
    cause, shaded from the 5th to the 95th percentile.
    """
    fig = new_figure(FIT_SIZE)
    ax = fig.subplots()
    if band is not None and len(band):
        shade = {"color": "#4a7fb5", "alpha": 0.22, "zorder": 1, "label": "5th–95th percentile"}
        if len(band) > 1:
            ax.fill_between(band["x"], band["p5"], band["p95"], lw=0, **shade)
        else:  # one value: a bar, since there is no width to fill between
            ax.vlines(band["x"], band["p5"], band["p95"], lw=12, **shade)
    groups = list(dict.fromkeys(points["group"])) if len(points) else []
    cmap = _cmap("tab10" if len(groups) <= 10 else "viridis")
    show_groups = len(groups) > 1
    for k, g in enumerate(groups):
        sel = points[points["group"] == g]
        color = cmap(k % 10) if len(groups) <= 10 else cmap(k / max(1, len(groups) - 1))
        many = band is not None and len(points) > 200  # hundreds of draws per value: thin rings
        ax.scatter(
            sel["x"],
            sel["y"],
            s=18 if many else 46,
            facecolors="none",
            edgecolors=[color],
            linewidths=0.7 if many else 1.4,
            label=g if show_groups else None,
            zorder=3,
        )
    if not show_groups and len(points):
        ax.scatter([], [], s=46, facecolors="none", edgecolors="0.35", label="trial")
    if len(means):
        ax.scatter(means["x"], means["mean"], s=34, color="black", zorder=4, label="mean")
    slope, intercept = fit.get("slope", math.nan), fit.get("intercept", math.nan)
    if np.isfinite(slope) and len(points):
        lo, hi = float(np.nanmin(points["x"])), float(np.nanmax(points["x"]))
        pad = 0.04 * (hi - lo)
        xs = np.array([lo - pad, hi + pad])
        r2 = fit.get("r2", math.nan)
        sign = "+" if intercept >= 0 else "−"
        label = (
            f"y = {slope:.4g} x {sign} {abs(intercept):.4g}\n"
            f"R² = {fmt_number(r2, 3)}, n = {int(fit.get('n', 0))}"
        )
        ax.plot(xs, slope * xs + intercept, "--", color="black", lw=1.3, label=label, zorder=2)
    if categories is not None:
        ax.set_xticks(range(len(categories)), list(categories))
    ax.set_xlabel(axis_label(parameter))
    ax.set_ylabel(axis_label(measure))
    ax.set_title(
        "\n".join(wrap_text(title, 90) + (wrap_text(note, 90) if note else [])), fontsize=10.5
    )
    ax.grid(True, alpha=0.3)
    if len(points):
        ax.legend(loc="best", fontsize=8.5, framealpha=0.9)
        ymin, ymax = ax.get_ylim()
        ax.set_ylim(ymin, ymax + 0.18 * (ymax - ymin))  # head room for the legend
    else:
        ax.text(
            0.5,
            0.5,
            "no completed trial with a value",
            ha="center",
            va="center",
            transform=ax.transAxes,
            color="0.4",
        )
    return fig


# -- one trial's time series (paper Figs. 5 and 6) -------------------------------------------


def _column(samples: pd.DataFrame, name: str) -> np.ndarray:
    """A numeric sample column (all NaN if absent)."""
    if name not in samples:
        return np.full(len(samples), np.nan)
    return pd.to_numeric(samples[name], errors="coerce").to_numpy(dtype=float)


def timeseries_figure(
    samples: pd.DataFrame,
    contacts: Sequence[tuple[str, float]],
    pull: tuple[float, float] | None,
    title: str,
    pull_complete: bool = True,
    note: str = "",
    forces: pd.DataFrame | None = None,
) -> Any:
    """Five stacked panels sharing time: (A) references and bending, (B) errors, (C) duty,
    (D) Fx, (E) Fy; dashed contact lines (red F1, blue F2) and the shaded pull window. The
    force panels draw ``forces`` (forces.csv, the load cell's rate) when it has rows, else the
    once-per-tick values of ``samples``."""
    # Fixed margins, not constrained layout: the content is known and this is 2x faster.
    fig = new_figure(A4_PORTRAIT, layout=None)
    axes = fig.subplots(5, 1, sharex=True, gridspec_kw={"height_ratios": [1.35, 1, 1, 1, 1]})
    fig.subplots_adjust(left=0.105, right=0.80, top=0.925, bottom=0.05, hspace=0.2)
    t = _column(samples, "t_s")
    a, b, c, d, e = axes
    for f, n in (("F1", "1"), ("F2", "2")):
        a.plot(
            t,
            _column(samples, f"{f}_ref_deg"),
            color=COLORS[f"{f}_ref"],
            lw=1.3,
            label=f"$R^{{ref}}_{n}$ ({f})",
        )
    for f, n in (("F1", "1"), ("F2", "2")):
        a.plot(t, _column(samples, f"{f}_y_deg"), color=COLORS[f], lw=1.0, label=f"$y_{n}$ ({f})")
        b.plot(
            t,
            _column(samples, f"{f}_error_deg"),
            color=COLORS[f],
            lw=1.0,
            label=f"$e_{{{n}}}$ ({f})",
        )
        c.plot(
            t, _column(samples, f"{f}_duty_pct"), color=COLORS[f], lw=1.0, label=f"$d_{n}$ ({f})"
        )
    fast = forces is not None and len(forces) > 0 and "t_s" in forces
    table, rate = (forces, " (load cell rate)") if fast else (samples, "")
    tf = _column(table, "t_s")  # type: ignore[arg-type]
    d.plot(
        tf,
        _column(table, "Fx_N"),  # type: ignore[arg-type]
        color="black",
        lw=0.6 if fast else 0.9,
        label=f"$F_X${rate}",
    )
    e.plot(
        tf,
        _column(table, "Fy_N"),  # type: ignore[arg-type]
        color="black",
        lw=0.6 if fast else 0.9,
        label=f"$F_Y${rate}",
    )
    a.set_ylabel("bending (deg)")
    b.set_ylabel("error $e_t$ / $e_f$ (deg)")
    c.set_ylabel("duty cycle (%)")
    d.set_ylabel("$F_X$ (N)")
    e.set_ylabel("$F_Y$ (N)")
    e.set_xlabel("time (s)")
    seen = set()
    for ax in axes:
        if pull is not None:
            ax.axvspan(
                pull[0],
                pull[1],
                color="0.85",
                zorder=0,
                label=("pull" if pull_complete else "pull (cut short)") if ax is a else None,
            )
        for finger, tc in contacts:
            color = COLORS.get(finger, "0.3")
            first = ax is a and finger not in seen
            ax.axvline(
                tc,
                color=color,
                ls="--",
                lw=1.1,
                zorder=1,
                label=f"{finger} contact" if first else None,
            )
            if ax is a:
                seen.add(finger)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=8.5)
    b.axhline(0.0, color="0.5", lw=0.6)
    for letter, ax in zip("ABCDE", axes):
        ax.set_title(f"({letter})", loc="left", fontsize=10, fontweight="bold", pad=3)
        ax.legend(
            loc="upper left",
            bbox_to_anchor=(1.005, 1.0),
            fontsize=8,
            frameon=False,
            borderaxespad=0.0,
            handlelength=1.6,
        )
    if t.size and np.isfinite(t).any():
        a.set_xlim(float(np.nanmin(t)), float(np.nanmax(t)))
    fig.align_ylabels(axes)
    fig.suptitle(title + (f"\n{note}" if note else ""), fontsize=10.5, y=0.99, va="top")
    return fig


# -- CDF of |e_t| (paper Sec. III, thresholds e_tr) --------------------------------------------


def cdf_figure(
    errors: Mapping[str, np.ndarray],
    p80: Mapping[str, float],
    thresholds: Mapping[str, float],
    sources: Mapping[str, str],
    title: str,
) -> Any:
    """The empirical CDF of |e_t| per finger, its 80th percentile and the configured e_tr."""
    fig = new_figure(FIT_SIZE)
    ax = fig.subplots()
    xmax = 0.0
    for n, (f, e) in enumerate(errors.items(), start=1):
        color = COLORS.get(f, "0.3")
        if e.size:
            xs = np.sort(e)
            ys = np.arange(1, xs.size + 1) / xs.size
            ax.step(
                xs,
                ys,
                where="post",
                color=color,
                lw=1.5,
                label=f"{f}: empirical CDF of $|e_{{t,{n}}}|$ (n = {xs.size})",
            )
            xmax = max(xmax, float(np.percentile(xs, 99.5)))
            q = p80.get(f, math.nan)
            if np.isfinite(q):
                ax.axvline(
                    q, color=color, ls="--", lw=1.2, label=f"{f}: 80th percentile = {q:.2f} deg"
                )
                ax.plot([q], [0.8], "o", color=color, ms=5, zorder=4)
        thr = thresholds.get(f)
        if thr is not None:
            ax.axvline(
                thr,
                color=color,
                ls=":",
                lw=1.8,
                label=f"{f}: $e_{{tr,{n}}}$ = {thr:.2f} deg ({sources.get(f, '?')})",
            )
            xmax = max(xmax, thr)
    ax.axhline(0.8, color="0.4", lw=0.8, ls="-.", label="0.8")
    ax.set_xlim(0.0, 1.15 * xmax if xmax > 0 else 1.0)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel("tracking error $|e_t|$ (deg)")
    ax.set_ylabel("cumulative fraction (–)")
    ax.set_title(title, fontsize=11)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8.5, framealpha=0.95)
    return fig
