"""Reports of real twin runs: the pull-out sweep (paper Fig. 9) and tracking validation (Fig. 3)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from softgrip_lab.protocol.loader import load_protocol
from softgrip_lab.report import stats as S
from softgrip_lab.report import write_reports
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.runner import run_loaded

REPO = Path(__file__).resolve().parents[2]


def _pages(path: Path) -> int:
    return len(re.findall(rb"/Type\s*/Page(?![A-Za-z])", path.read_bytes()))


def _run(name: str, out: Path):
    """Run a shipped protocol on the default twin (not a rig file, which may change)."""
    loaded = load_protocol(REPO / "protocols" / f"{name}.yaml")
    return run_loaded(loaded, RigFile(), "default twin", out, seed=0)


@pytest.fixture(scope="module")
def pullout(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("po") / "run"
    _run("pullout_sweep", out)
    return out


@pytest.mark.slow
def test_pullout_sweep_report(pullout: Path) -> None:
    # how long this takes is bench/report_speed.py's figure, not an assertion here
    notes = write_reports(pullout)
    assert notes == []
    # title + stats, peak_pullout_N vs mu, time series, failed-trials table
    assert _pages(pullout / "report.pdf") == 4
    names = sorted(p.name for p in (pullout / "figures").glob("*.png"))
    # mu = 5 is the largest: its first trial is 25 (6 points x 5 repeats, point-major)
    assert names == ["fit_peak_pullout_N_vs_mu.png", "timeseries_trial_025.png"]
    summary = pd.read_csv(pullout / "summary.csv")
    stats = pd.read_csv(pullout / "stats.csv")
    assert list(stats["mu"]) == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert (stats["n"] == 5).all() and (stats["n_failed"] == 0).all()
    by_mu = summary.groupby("mu")["peak_pullout_N"]
    assert_allclose(stats["mean"], by_mu.mean().to_numpy(), rtol=1e-12)
    assert_allclose(stats["std"], by_mu.std(ddof=1).to_numpy(), rtol=1e-12)
    fits = pd.read_csv(pullout / "fits.csv")
    slope, intercept = np.polyfit(summary["mu"], summary["peak_pullout_N"], 1)
    assert_allclose(
        fits.loc[0, ["slope", "intercept"]].astype(float), [slope, intercept], rtol=1e-10
    )
    assert fits.loc[0, "slope"] > 0  # the paper's roughly linear rise with mu


def test_pullout_timeseries_marks_contacts_and_pull(pullout: Path) -> None:
    from softgrip_lab.report import figures, pdf

    figures.use_agg()
    view = S.load_view(pullout)
    pages = pdf._timeseries_page(view)
    try:
        axes = pages[0].fig.axes
        events = view.events(25)
        contacts = {e["finger"]: e["t_s"] for e in events if e["event"] == "contact"}
        dashed = {
            ln.get_label(): ln.get_xdata()[0]
            for ln in axes[0].get_lines()
            if ln.get_linestyle() == "--"
        }
        assert dashed == {"F1 contact": contacts["F1"], "F2 contact": contacts["F2"]}
        pull = [e["t_s"] for e in events if e.get("kind") == "pull"]
        spans = [p for p in axes[0].patches if p.get_label() == "pull"]
        assert len(spans) == 1
        x0, x1 = spans[0].get_x(), spans[0].get_x() + spans[0].get_width()
        assert_allclose([x0, x1], pull)
        colors = {ln.get_label(): ln.get_color() for ln in axes[0].get_lines()}
        assert colors["$R^{ref}_1$ (F1)"] == figures.COLORS["F1_ref"]
        assert colors["$y_2$ (F2)"] == figures.COLORS["F2"]
    finally:
        pdf.close_all(pages)


def test_tracking_validation_report(tmp_path: Path) -> None:
    out = tmp_path / "run"
    run = _run("tracking_validation", out)
    notes = write_reports(out)
    assert notes == ["no swept parameter: no fit figures"]
    # title + stats, time series, CDF, failed-trials table
    assert _pages(out / "report.pdf") == 4
    assert (out / "figures" / "cdf_abs_error.png").stat().st_size > 5_000
    stats = pd.read_csv(out / "stats.csv")
    assert list(stats.columns) == ["measure", "n", "mean", "std", "min", "max", "n_failed"]
    assert len(stats) == 4 and (stats["n"] == 1).all()
    # F2's triangle window is the measure's window: its 80th percentile agrees
    errors = S.triangle_abs_errors(S.load_view(out))
    measure = float(run.summary.loc[0, "F2_error_p80_deg"])
    assert abs(np.percentile(errors["F2"], 80) - measure) < 0.1
