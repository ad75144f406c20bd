"""The report's contact-detection page: per swept parameter that moves the detector, the
latency and force at detection, and the false and missed rates, per finger (the numbers are
:mod:`softgrip_lab.report.detection_stats`')."""

from __future__ import annotations

from typing import Any

import pandas as pd

from softgrip_lab.report import figures as F
from softgrip_lab.report.detection_stats import (
    detection_frame,
    detection_parameters,
    detection_rates,
)
from softgrip_lab.report.view import RunView

_COLOURS = {"F1": "#c0504d", "F2": "#4a7fb5"}
_NOTE = (
    "Scored against the twin's truth (the first tick each finger touches the object). "
    "False: the detector fired with nothing touched; missed: it did not fire before the duty "
    "saturated (or at all) while the finger touched. Latency: detected minus touched, medians "
    "over the detections that found a touch."
)


def detection_figure(rates: pd.DataFrame, parameter: str) -> Any:
    """Two panels against ``parameter``: the latency (s) and force (N) at detection, and the
    share of trials with a false and with a missed contact, per finger."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=F.FIT_SIZE, layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    force = top.twinx()
    for finger, r in rates.groupby("finger", sort=False):
        c = _COLOURS.get(str(finger), "black")
        top.plot(r[parameter], r["latency_s"], "o-", color=c, label=f"{finger} latency")
        force.plot(r[parameter], r["force_N"], "s--", color=c, mfc="white", label=f"{finger} force")
        bottom.plot(r[parameter], r["false_rate"], "o-", color=c, label=f"{finger} false")
        bottom.plot(r[parameter], r["missed_rate"], "x:", color=c, ms=8, label=f"{finger} missed")
    top.set_ylabel("latency at detection (s)")
    force.set_ylabel("force at detection (N)")
    bottom.set_ylabel("share of trials")
    bottom.set_ylim(-0.05, 1.05)
    bottom.set_xlabel(F.axis_label(parameter))
    lines = top.get_legend_handles_labels()
    extra = force.get_legend_handles_labels()
    top.legend(lines[0] + extra[0], lines[1] + extra[1], fontsize=7, loc="best")
    bottom.legend(fontsize=7, loc="best")
    fig.suptitle(f"Contact detection vs {parameter}", fontsize=11)
    top.set_title("\n".join(F.wrap_text(_NOTE, 140)), fontsize=7, loc="left")
    return fig


def detection_pages(view: RunView) -> list[tuple[Any, str]]:
    """(figure, PNG name) per swept parameter that moves the detector; none for a run that is
    not on the twin, never arms the detector or sweeps none of them."""
    parameters = detection_parameters(view)
    if not parameters:
        return []
    frame = detection_frame(view)
    if frame.empty:
        view.note("no completed trial has data: no contact-detection page")
        return []
    pages = []
    for p in parameters:
        rates = detection_rates(frame, p)
        if rates.empty:
            view.note(f"contact detection vs {p}: no finger touched or detected anything")
            continue
        pages.append((detection_figure(rates, p), f"detection_{p}.png"))
    return pages
