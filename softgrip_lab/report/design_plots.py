"""Figures of a controller design: the root locus in the style of the paper's Fig. 6 and the loops'
step and ramp responses. Everything plotted comes from :mod:`softgrip_lab.control.gain_design`.

Each function selects the Agg backend before touching pyplot (no display needed) and returns a
:class:`matplotlib.figure.Figure` the caller saves and closes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from softgrip_lab.control.gain_design import Response, RootLocusData

INSET_BOX = (-0.2, 1.05, -0.3, 0.3)  # x0, x1, y0, y1 of the zoom around the slow poles
_BRANCH_COLORS = ("#1f5fd6", "#1a9e1a", "#d62728", "#9467bd", "#ff7f0e", "#17becf")
_MAGENTA = "#d020d0"
_ZERO_BLUE = "#1f5fd6"


def _plt():
    """pyplot with the Agg backend (imported late so importing this module selects nothing)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _draw_branches(ax: Axes, data: RootLocusData, arrows: bool) -> None:
    """Each branch as a solid line, with an arrow in the direction of growing K."""
    for j in range(data.branches.shape[1]):
        z = data.branches[:, j]
        color = _BRANCH_COLORS[j % len(_BRANCH_COLORS)]
        ax.plot(z.real, z.imag, "-", color=color, lw=1.3, zorder=2)
        if arrows:
            _arrow(ax, z, color)


def _arrow(ax: Axes, z: np.ndarray, color: str) -> None:
    """An arrowhead halfway along the visible part of a branch (where it is inside the view)."""
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    inside = np.flatnonzero((z.real > x0) & (z.real < x1) & (z.imag > y0) & (z.imag < y1))
    if inside.size < 3:
        return
    steps = np.abs(np.diff(z[inside]))
    length = np.concatenate([[0.0], np.cumsum(steps)])
    i = inside[int(np.searchsorted(length, length[-1] / 2))]
    i = min(max(i, 1), len(z) - 2)
    ax.annotate(
        "",
        xy=(z[i + 1].real, z[i + 1].imag),
        xytext=(z[i - 1].real, z[i - 1].imag),
        arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.2, "mutation_scale": 14},
        zorder=3,
    )


def _draw_markers(
    ax: Axes, zeros: np.ndarray, poles: np.ndarray, chosen: np.ndarray, size: float
) -> None:
    """Open-loop poles 'x', zeros 'o' and the chosen gain's closed-loop poles (magenta squares)."""
    ax.plot(
        poles.real, poles.imag, "x", color="k", ms=size, mew=1.6, zorder=5, label="open-loop poles"
    )
    ax.plot(
        zeros.real,
        zeros.imag,
        "o",
        mfc="none",
        mec="k",
        ms=size,
        mew=1.3,
        zorder=5,
        label="open-loop zeros",
    )
    ax.plot(
        chosen.real,
        chosen.imag,
        "s",
        color=_MAGENTA,
        ms=size * 0.8,
        zorder=6,
        label="closed-loop poles",
    )


def _unit_circle(ax: Axes) -> None:
    """The stability boundary |z| = 1, dashed."""
    th = np.linspace(0.0, 2.0 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), "--", color="0.45", lw=1.0, zorder=1)


def _main_limits(data: RootLocusData, zeros: np.ndarray, poles: np.ndarray) -> tuple[tuple, tuple]:
    """A view holding the unit circle, the finite zeros and poles, and the loci near them.

    Branches running off to infinity are cut at 2.2 times the farthest zero or pole, which keeps
    the break-in points of the paper's loci (about twice the zero's distance) in view.
    """
    marks = np.concatenate([zeros, poles, [1.0, -1.0, 1j, -1j]])
    radius = 2.2 * float(np.max(np.abs(marks)))
    z = data.branches.ravel()
    near = np.concatenate([z[np.abs(z) <= radius], marks])
    x0, x1 = float(near.real.min()), float(near.real.max())
    # Asymptotes to +-j inf would make a tall sliver of a plot: at most a square view.
    y = min(max(float(np.max(np.abs(near.imag))), 1.0), 0.5 * (x1 - x0))
    pad = 0.06 * max(x1 - x0, 2.0 * y)
    return (x0 - pad, x1 + pad), (-y - pad, y + pad)


def _inset_bounds(ax: Axes, data: RootLocusData) -> tuple[float, float, float, float]:
    """Where the zoom goes (axes fraction): the candidate spot covering the fewest locus points."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    bx0, bx1, by0, by1 = INSET_BOX
    width = 0.42
    # Both axes have equal aspect, so the inset's height follows from the two data boxes.
    height = width * (by1 - by0) / (bx1 - bx0) * (x1 - x0) / (y1 - y0)
    # A grid of spots, top-left first so that ties go where the paper's inset is; the margins
    # keep the inset's own tick labels off the main axes' labels.
    spots = [
        (float(sx), float(sy))
        for sy in np.linspace(0.97 - height, 0.1, 9)
        for sx in np.linspace(0.1, 0.97 - width, 9)
    ]
    z = data.branches.ravel()
    u, v = (z.real - x0) / (x1 - x0), (z.imag - y0) / (y1 - y0)
    frame = (
        (bx0 - x0) / (x1 - x0),
        (bx1 - x0) / (x1 - x0),
        (by0 - y0) / (y1 - y0),
        (by1 - y0) / (y1 - y0),
    )

    def cost(spot: tuple[float, float]) -> float:
        sx, sy = spot
        hits = np.count_nonzero((u > sx) & (u < sx + width) & (v > sy) & (v < sy + height))
        covers_frame = (
            frame[1] > sx and frame[0] < sx + width and frame[3] > sy and frame[2] < sy + height
        )
        return hits + (1e9 if covers_frame else 0.0)

    sx, sy = min(spots, key=cost)
    return sx, sy, width, height


def _inset(
    ax: Axes,
    data: RootLocusData,
    zeros: np.ndarray,
    poles: np.ndarray,
    chosen: np.ndarray,
    highlight_zero: float | None,
) -> Axes:
    """The zoom around the slow poles, framed by a dashed box on the main axes."""
    x0, x1, y0, y1 = INSET_BOX
    ax.add_patch(_rect(x0, y0, x1 - x0, y1 - y0))
    sub = ax.inset_axes(_inset_bounds(ax, data))
    sub.set_xlim(x0, x1)
    sub.set_ylim(y0, y1)
    _unit_circle(sub)
    _draw_branches(sub, data, arrows=True)
    _draw_markers(sub, zeros, poles, chosen, size=6)
    if highlight_zero is not None:
        sub.plot([highlight_zero], [0.0], "o", color=_ZERO_BLUE, ms=7, zorder=7)
    sub.set_aspect("equal", adjustable="box")
    sub.tick_params(labelsize=7)
    sub.grid(True, lw=0.3, alpha=0.5)
    sub.set_facecolor("white")
    for spine in sub.spines.values():
        spine.set_linestyle("--")
    return sub


def _rect(x: float, y: float, w: float, h: float):
    """A dashed, unfilled rectangle patch."""
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, h, fill=False, ls="--", lw=0.9, ec="k", zorder=4)


def plot_root_locus(
    data: RootLocusData,
    chosen_gain: float,
    zeros: np.ndarray | Sequence[complex],
    poles: np.ndarray | Sequence[complex],
    ax: Axes | None = None,
    *,
    highlight_zero: float | None = None,
    gain_name: str = "K",
    label: str = "",
) -> Figure:
    """Root locus as the paper's Fig. 6: branches with arrows, unit circle, inset zoom.

    ``label`` (e.g. the finger and the rig) starts the title.
    """
    plt = _plt()
    own_figure = ax is None
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.5, 6.6), layout="constrained")
    else:
        fig = ax.get_figure()
    z, p = np.asarray(zeros, complex), np.asarray(poles, complex)
    chosen = data.poles_at(chosen_gain)
    xlim, ylim = _main_limits(data, z, p)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    _unit_circle(ax)
    _draw_branches(ax, data, arrows=True)
    _draw_markers(ax, z, p, chosen, size=8)
    _inset(ax, data, z, p, chosen, highlight_zero)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("Re(z)")
    ax.set_ylabel("Im(z)")
    ax.grid(True, lw=0.3, alpha=0.5)
    if own_figure:
        fig.legend(loc="outside lower center", ncols=3, fontsize=8, frameon=False)
    else:
        ax.legend(loc="best", fontsize=8, framealpha=0.9)
    lead = f"{label}: root locus" if label else "Root locus"
    ax.set_title(f"{lead}, closed-loop poles at {gain_name} = {chosen_gain:g}", fontsize=10)
    return fig


def _time_axis(resp: Response, unit: str) -> tuple[np.ndarray, str]:
    """The time values and axis label: seconds or samples."""
    if unit == "s":
        return resp.t_s, "time (s)"
    return resp.k.astype(float), "time (samples)"


def plot_responses(step: Response, ramp: Response, time_unit: str = "s", label: str = "") -> Figure:
    """Force loop step response, tracking loop ramp response with its reference, ramp error.

    ``label`` (e.g. the finger and the rig) is the figure's title.
    """
    plt = _plt()
    fig, (top, mid, bottom) = plt.subplots(
        3, 1, figsize=(7.5, 8.0), layout="constrained", height_ratios=(1.0, 1.0, 0.7)
    )
    if label:
        fig.suptitle(label, fontsize=11)
    t, label = _time_axis(step, time_unit)
    top.step(t, step.ref, where="post", color="0.4", ls="--", lw=1.0, label="setpoint step")
    top.plot(t, step.y, "o-", color="#d62728", ms=2.5, lw=1.2, label="y (force loop T_f)")
    top.set_ylabel("bending y (deg)")
    top.set_title("Force loop D_f G: step of the setpoint y_con + e_des", fontsize=10)
    top.legend(loc="lower right", fontsize=8)
    t, label_r = _time_axis(ramp, time_unit)
    mid.plot(t, ramp.ref, "--", color="#1a9e1a", lw=1.2, label="ramp reference R")
    mid.plot(t, ramp.y, "-", color="#1f5fd6", lw=1.2, label="y (tracking loop T_t)")
    mid.set_ylabel("bending (deg)")
    mid.set_title("Tracking loop D_t G: ramp reference", fontsize=10)
    mid.legend(loc="upper left", fontsize=8)
    bottom.plot(t, ramp.error, "-", color="#1f5fd6", lw=1.2)
    bottom.axhline(0.0, color="0.4", lw=0.8)
    bottom.set_ylabel("error e_t (deg)")
    bottom.set_title("Tracking error on the ramp (goes to zero: the loop is type 2)", fontsize=10)
    top.set_xlabel(label)
    mid.set_xlabel(label_r)
    bottom.set_xlabel(label_r)
    for ax in (top, mid, bottom):
        ax.grid(True, lw=0.3, alpha=0.5)
    return fig
