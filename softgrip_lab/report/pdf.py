"""Assemble the report pages from a :class:`~softgrip_lab.report.stats.RunView`; write the PNGs
and ``report.pdf`` (atomically: a half-written report never appears under its name)."""

from __future__ import annotations

import io
import os
import re
import secrets
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.data.atomic import write_bytes_atomic
from softgrip_lab.data.manifest import RigRecord
from softgrip_lab.report import figures as F
from softgrip_lab.report import pages as P
from softgrip_lab.report import robustness as R
from softgrip_lab.report import stats as S
from softgrip_lab.report.expectations import expect_pages

PDF_NAME = "report.pdf"
FIGURES_DIR = "figures"
PNG_DPI = 130
_PNG_PREFIXES = ("fit_", "timeseries_", "cdf_", "sensitivity_", "object_path", "detection_")


@dataclass
class Page:
    """One PDF page; ``png`` names the figures/ file it is also saved as (None: PDF only)."""

    fig: Any
    png: str | None = None


def _safe(name: str) -> str:
    """A file-name-safe version of a measure or parameter name."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name) or "_"


def _guard(view: S.RunView, what: str, build: Callable[[], list[Page]]) -> list[Page]:
    """Build pages; a failure becomes a note (and no page) instead of a failed report."""
    try:
        return build()
    except ConfigError:  # the run's data are corrupt (located): no report may rest on them
        raise
    except Exception as exc:  # noqa: BLE001 - the report says what it could not draw
        view.note(f"could not draw {what}: {type(exc).__name__}: {exc}")
        return []


# -- the pages -------------------------------------------------------------------------------


def _rig_text(rig: RigRecord | None) -> str:
    """The manifest's rig as one line."""
    if rig is None:
        return "–"
    parts = [str(rig.name or "?")]
    if rig.path:
        parts[0] += f" ({rig.path})"
    if "Ts_s" in rig.model_fields_set:
        parts.append(f"Ts = {rig.Ts_s} s")
    if rig.clock:
        parts.append(f"{rig.clock} clock")
    if rig.devices:
        parts.append("devices: " + ", ".join(f"{k}={v}" for k, v in rig.devices.items()))
    return "; ".join(parts)


def _title(view: S.RunView, stats: pd.DataFrame) -> list[Page]:
    """The title page(s) with the run metadata and the stats table."""
    m = view.manifest
    proto = view.protocol or {}
    name = str(m.protocol or proto.get("name") or view.dir.name)
    status: str = m.status or "unknown"
    if m.reason:
        status += f": {m.reason}"
    summary = view.summary
    n_done = int((summary["status"] == S.COMPLETED).sum()) if len(summary) else 0
    known = m.model_fields_set
    expected = "?" if m.n_trials is None else m.n_trials
    info = [
        ("run directory", str(view.dir)),
        ("rig", _rig_text(m.rig if "rig" in known else None)),
        ("status", status),
        ("start (UTC)", m.start_utc or "–"),
        ("end (UTC)", m.end_utc or "– (not finished)"),
        ("seed", str(m.seed) if "seed" in known else "–"),
        ("package version", m.version or "–"),
        ("protocol sha256", m.protocol_sha256 or "–"),
        ("swept", ", ".join(view.swept) or "nothing (one point)"),
        *([("varied", ", ".join(view.varied))] if view.varied else []),
        (
            "trials",
            (
                f"{len(summary)} with data of {expected}; {n_done} completed, "
                f"{len(summary) - n_done} failed or aborted"
            ),
        ),
    ]
    description = str(proto.get("description") or "")
    table = stats.copy()
    figs = P.title_pages(name, description, info, table, view.notes)
    return [Page(f) for f in figs]


def _fit_pages(view: S.RunView, fits: pd.DataFrame) -> list[Page]:
    """One figure per measure and swept parameter (paper Figs. 7 and 9)."""
    if not view.swept:
        view.note("no swept parameter: no fit figures")
        return []
    if not view.measures:
        view.note("the protocol names no measure: no fit figures")
        return []
    done = view.completed
    if done.empty:
        view.note("no completed trial: no fit figures")
        return []
    numeric = S.numeric_parameters(view.summary, view.swept)
    pages = []
    for measure in view.measures:
        for param in view.swept:

            def page(m: str = measure, p: str = param) -> list[Page]:
                return [_fit_page(view, done, fits, m, p, numeric)]

            pages += _guard(view, f"{measure} vs {param}", page)
    return pages


def _fit_page(
    view: S.RunView,
    done: pd.DataFrame,
    fits: pd.DataFrame,
    measure: str,
    param: str,
    numeric: Sequence[str],
) -> Page:
    """measure vs param: every completed trial, the mean per value, the fitted line."""
    others = [p for p in view.swept if p != param]
    y = pd.to_numeric(done[measure], errors="coerce").to_numpy(dtype=float)
    is_num = param in numeric
    if is_num:
        x = pd.to_numeric(done[param], errors="coerce").to_numpy(dtype=float)
        categories = None
    else:
        labels = [str(v) for v in done[param]]
        categories = list(dict.fromkeys(str(v) for v in view.summary[param]))
        x = np.array([categories.index(v) for v in labels], dtype=float)
    if others:
        group = [
            ", ".join(f"{p} = {F.fmt_number(v)}" for p, v in zip(others, row))
            for row in done[others].itertuples(index=False, name=None)
        ]
    else:
        symbol = F.axis_label(param).rsplit(" (", 1)[0]
        group = [
            f"{symbol} = {F.fmt_number(v) if is_num else v}" for v in (x if is_num else done[param])
        ]
    points = pd.DataFrame({"x": x, "y": y, "group": group})
    points = points[np.isfinite(points["x"]) & np.isfinite(points["y"])]
    means = points.groupby("x", sort=True)["y"].mean().reset_index(name="mean")
    band = R.percentile_band(points["x"], points["y"]) if view.varied else None
    fit: Mapping[Any, Any] = {}  # a row of the fits table: names, numbers
    if is_num:
        row = fits[(fits["measure"] == measure) & (fits["parameter"] == param)]
        fit = row.iloc[0].to_dict() if len(row) else {}
    n_failed = int((view.summary["status"] != S.COMPLETED).sum())
    notes = []
    if n_failed:
        notes.append(f"{n_failed} failed/aborted trial(s) not shown")
    if others:
        notes.append(f"pooled over {', '.join(others)}")
    if view.varied:
        notes.append(f"band: 5th-95th percentile over {len(view.varied)} varied parameter(s)")
    line = bool(fit) and np.isfinite(fit.get("slope", np.nan))
    if not is_num:
        notes.append(f"{param} is not numeric: no fit line")
    elif not line:
        notes.append(f"fewer than 2 distinct {param} values with data: no fit line")
    title = f"{measure} vs {param}: {len(points)} completed trial(s) with a value"
    fig = F.fit_figure(
        points,
        means,
        fit,
        param,
        measure,
        title,
        note="; ".join(notes),
        categories=categories,
        band=band,
    )
    return Page(fig, f"fit_{_safe(measure)}_vs_{_safe(param)}.png")


def _values_text(view: S.RunView, index: int) -> str:
    """'mu = 4, repeat 0' for a trial."""
    row = view.summary[view.summary["trial"] == index]
    if row.empty:
        return ""
    r = row.iloc[0]
    parts = [f"{p} = {F.fmt_number(r[p])}" for p in view.swept]
    if not S.is_missing(r.get("repeat")):
        parts.append(f"repeat {F.fmt_number(r['repeat'])}")
    parts.append(str(r["status"]))
    return ", ".join(parts)


def _timeseries_page(view: S.RunView) -> list[Page]:
    """The representative trial's stacked time series (paper Figs. 5 and 6)."""
    index, why = S.representative_trial(view)
    if index is None:
        view.note("no trial has data: no time-series figure")
        return []
    samples = view.samples(index)
    if samples is None:
        view.note(f"trial {index} (the representative trial) has no samples: no time-series figure")
        return [
            Page(
                P.message_figure(
                    f"Representative trial {index}",
                    [f"{why}.", "Its samples.csv is missing or empty."],
                )
            )
        ]
    events = view.events(index)
    t = pd.to_numeric(samples["t_s"], errors="coerce")
    line = S.trial_timeline(events, float(t.max()))
    values = _values_text(view, index)
    title = f"Trial {index} ({values}): {why}"
    note = (
        "references green/magenta (tracking: $R^{ref}$; force: $y_{con}$ + $e_{des}$), "
        "F1 red, F2 blue; dashed: contact detected"
    )
    if not line.contacts:
        note += "\nno contact detected in this trial"
    fig = F.timeseries_figure(
        samples,
        line.contacts,
        line.pull,
        title,
        pull_complete=line.pull_complete,
        note=note,
        forces=view.forces(index),
    )
    return [Page(fig, f"timeseries_trial_{index:03d}.png")]


def _cdf_page(view: S.RunView) -> list[Page]:
    """Empirical CDF of |e_t| in the triangle windows, 80th percentile, configured e_tr."""
    if not S.has_triangle(view):
        return []
    errors = S.triangle_abs_errors(view)
    if not any(e.size for e in errors.values()):
        view.note(
            "the protocol has a triangle step but no completed trial has tracking samples "
            "in its windows: no CDF figure"
        )
        return []
    p80 = {f: float(np.percentile(e, 80)) if e.size else float("nan") for f, e in errors.items()}
    thresholds, sources = S.contact_thresholds(view)
    n = int(view.completed["trial"].isin(view.trial_indexes).sum())
    fig = F.cdf_figure(
        errors,
        p80,
        thresholds,
        sources,
        f"Empirical CDF of the tracking error $|e_t|$ in the triangle windows "
        f"({n} completed trial(s))",
    )
    return [Page(fig, "cdf_abs_error.png")]


def _object_path_page(view: S.RunView) -> list[Page]:
    """A free object's path in the plane, the fingers at its start and end (paper Fig. 8)."""
    from softgrip_lab.report.object_path import object_paths
    from softgrip_lab.report.object_plot import object_path_figure

    paths = object_paths(view)
    if not paths:
        return []
    index, _ = S.representative_trial(view)
    shown = next((p for p in paths if p.trial == index), paths[0])
    title = "Object path on the plate (rig frame)"
    return [Page(object_path_figure(paths, shown, title), "object_path.png")]


def _failed_page(view: S.RunView) -> list[Page]:
    """Failed or aborted trials with their reasons."""
    frame = S.failed_trials(view.summary, view.swept)
    expected = view.manifest.n_trials
    missing = max(0, expected - len(view.summary)) if expected is not None else 0
    return [Page(f) for f in P.failed_pages(frame, missing)]


def _detection_pages(view: S.RunView) -> list[Page]:
    """Contact detection scored against the twin's truth, vs each swept detector parameter."""
    from softgrip_lab.report.detection_pages import detection_pages

    return [Page(f, png) for f, png in detection_pages(view)]


def build_pages(
    view: S.RunView,
    stats: pd.DataFrame,
    fits: pd.DataFrame,
    robust: tuple[pd.DataFrame, pd.DataFrame] | None = None,
) -> list[Page]:
    """Every page in order: fits, robustness (``robust``: the spread and sensitivity tables of
    a run with varied parameters), time series, CDF and failed trials; the title page first
    (built last, so that it lists every note the other pages added)."""
    body = _fit_pages(view, fits)
    if robust is not None:
        from softgrip_lab.report.robustness_pages import robustness_pages

        body += _guard(
            view,
            "the robustness pages",
            lambda: [Page(f, png) for f, png in robustness_pages(view, *robust)],
        )
    body += _guard(view, "the contact-detection page", lambda: _detection_pages(view))
    body += _guard(view, "the time-series figure", lambda: _timeseries_page(view))
    body += _guard(view, "the CDF figure", lambda: _cdf_page(view))
    body += _guard(view, "the object path", lambda: _object_path_page(view))
    body += _guard(view, "the failed-trials table", lambda: _failed_page(view))
    body += _guard(view, "the failed expectations", lambda: [Page(f) for f in expect_pages(view)])
    title = _guard(view, "the title page", lambda: _title(view, stats))
    return title + body


# -- writing ---------------------------------------------------------------------------------


def save_png(fig: Any, path: Path, dpi: int = PNG_DPI) -> None:
    """Save a figure as PNG atomically; its layout is then frozen (the PDF page reuses it)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    # Constrained layout ran for this draw; positions are figure fractions, valid at any dpi.
    fig.set_layout_engine("none")
    write_bytes_atomic(path, buf.getvalue())


def write_pdf(pages: Sequence[Page], path: Path, title: str) -> None:
    """Write the pages with PdfPages into a temp file, then os.replace it onto ``path``."""
    from matplotlib.backends.backend_pdf import PdfPages

    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with PdfPages(tmp, metadata={"Title": title, "Creator": "softgrip-lab"}) as pdf:
            for page in pages:
                pdf.savefig(page.fig)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_figures(pages: Sequence[Page], folder: Path) -> list[Path]:
    """Save every page that has a PNG name into ``folder``; remove stale report PNGs."""
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for page in pages:
        if page.png:
            save_png(page.fig, folder / page.png)
            written.append(folder / page.png)
    keep = {p.name for p in written}
    for old in folder.glob("*.png"):
        if old.name.startswith(_PNG_PREFIXES) and old.name not in keep:
            old.unlink(missing_ok=True)
    return written


def close_all(pages: Sequence[Page]) -> None:
    """Free the figures' artists (they are not pyplot's: nothing else holds them)."""
    for page in pages:
        page.fig.clear()
