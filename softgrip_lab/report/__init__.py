"""Reports of a run, rebuilt from its directory alone (finished, aborted or killed).

* :func:`write_reports` writes ``stats.csv``, ``fits.csv``, ``figures/*.png`` and ``report.pdf``
  (and, for a run with varied parameters, ``spread.csv`` and ``sensitivity.csv``) and returns
  notes on what was missing.
* :func:`stats_table` is the stats.csv table, for the CLI to print at the end of a run.
* :func:`~softgrip_lab.report.rebuild.rebuild_reports` recomputes the measures into summary.csv.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from softgrip_lab.data.atomic import write_text_atomic
from softgrip_lab.report import stats as _stats

__all__ = ["stats_table", "write_reports"]


def stats_table(run_dir: Path | str) -> pd.DataFrame:
    """Per sweep point and measure: n, mean, std, min, max of completed trials, n_failed."""
    view = _stats.load_view(run_dir)
    return _stats.stats_frame(view.summary, view.swept, view.measures)


def _write_csv(frame: pd.DataFrame, path: Path) -> None:
    """A table as CSV (floats at full precision, NaN empty), written atomically."""
    write_text_atomic(path, frame.to_csv(index=False, lineterminator="\n"))


def _robustness_tables(view: _stats.RunView) -> tuple[pd.DataFrame, pd.DataFrame]:
    """spread.csv and sensitivity.csv of a run with varied parameters."""
    from softgrip_lab.report import robustness

    return (
        robustness.spread_frame(view.summary, view.swept, view.measures),
        robustness.sensitivity_frame(view.summary, view.swept, view.varied, view.measures),
    )


def write_reports(run_dir: Path | str) -> list[str]:
    """Write stats.csv, fits.csv, figures/*.png and report.pdf from the run directory alone;
    with varied parameters (a ``vary:`` section) also spread.csv and sensitivity.csv.

    Works on partial runs: what is missing is reported in the returned notes (and on the
    title page), never raised. Raises ConfigError, before writing anything, if ``run_dir`` is
    no run directory or a file it reads is corrupt (located).
    """
    from softgrip_lab.report import figures, pdf

    figures.use_agg()
    run = Path(run_dir)
    view = _stats.load_view(run)
    stats = _stats.stats_frame(view.summary, view.swept, view.measures)
    fits = _stats.fits_frame(view.summary, view.swept, view.measures)
    robust = _robustness_tables(view) if view.varied else None
    pages = pdf.build_pages(view, stats, fits, robust)  # reads the trials: corrupt data raise
    try:
        _write_csv(stats, run / "stats.csv")
        _write_csv(fits, run / "fits.csv")
        if robust is not None:
            _write_csv(robust[0], run / "spread.csv")
            _write_csv(robust[1], run / "sensitivity.csv")
        pdf.write_figures(pages, run / pdf.FIGURES_DIR)
        name = str(view.manifest.protocol or (view.protocol or {}).get("name") or run.name)
        pdf.write_pdf(pages, run / pdf.PDF_NAME, f"softgrip-lab report: {name}")
    finally:
        pdf.close_all(pages)
    return list(view.notes)
