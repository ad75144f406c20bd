"""Robustness report on a synthetic run with varied parameters, against independent computations.

The run sweeps mu over 0, 1, 2 with 150 draws per point (common draws: sample k has the same
values at every mu). peak_N rises monotonically with the wrap friction and does not depend on
the object's x; hold_deg falls with x and does not depend on the friction. Two trials failed
with absurd values, which must not count.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose
from scipy import stats as scipy_stats

from softgrip_lab.data.manifest import RunManifest
from softgrip_lab.data.summary import summary_columns
from softgrip_lab.data.writer import RunWriter
from softgrip_lab.report import robustness as R
from softgrip_lab.report import stats as S
from softgrip_lab.report import write_reports

FRICTION, X = "sim.finger_object_mu_kinetic", "object.x_mm"
VARIED = [FRICTION, X]
MEASURES = ["peak_N", "hold_deg"]
MUS = (0.0, 1.0, 2.0)
SAMPLES = 150
FAILED = {7: "wait_for_contact: no contact on F2 within timeout_s = 60 s", 305: "limit"}
PROTOCOL = """\
name: robust
parameters: {mu: 0}
sweep: {grid: {mu: [0, 1, 2]}}
vary:
  samples: 150
  parameters:
    sim.finger_object_mu_kinetic: {dist: uniform, low: 0.15, high: 0.25}
    object.x_mm: {dist: normal, mean: 0, sd: 1.5, apply: add}
object: {radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: arm}
steps:
  - kind: wait
    duration_s: 1
measures:
  peak_N: {signal: F_N, reduce: max}
  hold_deg: {signal: F1_y_deg, reduce: mean}
"""


def _rows(common: bool = True) -> list[dict[str, object]]:
    rng = np.random.default_rng(0)
    draws = [
        (rng.uniform(0.15, 0.25, SAMPLES), rng.normal(0, 1.5, SAMPLES))
        for _ in (MUS[:1] if common else MUS)
    ]
    rows = []
    for p, mu in enumerate(MUS):
        f, x = draws[0 if common else p]
        for s in range(SAMPLES):
            i = p * SAMPLES + s
            peak = 0.3 + 0.2 * mu + 3.0 * (f[s] - 0.2) * (1 + mu) + rng.normal(0, 0.002)
            hold = 10.0 - 2.0 * x[s] + rng.normal(0, 0.01)
            failed = i in FAILED
            rows.append(
                {
                    "trial": i,
                    "repeat": 0,
                    "sample": s,
                    "mu": mu,
                    FRICTION: f[s],
                    X: x[s],
                    "status": "failed" if failed else "completed",
                    "peak_N": 100.0 if failed else peak,
                    "hold_deg": 100.0 if failed else hold,
                    "reason": FAILED.get(i, ""),
                }
            )
    return rows


def make_run(run_dir: Path, common: bool = True, manifest_varied: bool = True) -> Path:
    writer = RunWriter(run_dir)
    writer.write_protocol(PROTOCOL)
    extra = {"varied": VARIED} if manifest_varied else {}
    writer.start_manifest(
        RunManifest(protocol="robust", swept=["mu"], n_trials=len(MUS) * SAMPLES, seed=3, **extra)
    )
    writer.write_summary(_rows(common), summary_columns(["mu"], MEASURES, VARIED))
    writer.finish("failed", "2 trials failed", trials_done=len(MUS) * SAMPLES)
    return run_dir


@pytest.fixture(scope="module")
def reported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    run = make_run(tmp_path_factory.mktemp("robust") / "run")
    return run, write_reports(run)


def _completed() -> pd.DataFrame:
    frame = pd.DataFrame(_rows())
    return frame[frame["status"] == "completed"]


# -- spread.csv -----------------------------------------------------------------------------


def test_spread_matches_numpy_percentile(reported) -> None:
    run, _ = reported
    spread = pd.read_csv(run / "spread.csv")
    assert list(spread.columns) == ["mu", "measure", "n", "mean", "p5", "p50", "p95"]
    done = _completed()
    assert len(spread) == len(MUS) * len(MEASURES)
    for _, row in spread.iterrows():
        v = done.loc[done["mu"] == row["mu"], row["measure"]].to_numpy()
        assert (
            row["n"]
            == v.size
            == SAMPLES - sum(1 for i in FAILED if i // SAMPLES == MUS.index(row["mu"]))
        )
        assert_allclose(
            [row["mean"], row["p5"], row["p50"], row["p95"]],
            [v.mean(), *np.percentile(v, [5, 50, 95])],
            rtol=1e-12,
        )
    assert spread["p95"].max() < 100  # the failed trials' values never count


def test_varied_columns_are_neither_swept_nor_measures(reported) -> None:
    run, _ = reported
    view = S.load_view(run)
    assert (view.swept, view.varied, view.measures) == (["mu"], VARIED, MEASURES)
    assert set(pd.read_csv(run / "stats.csv")["measure"]) == set(MEASURES)
    assert list(pd.read_csv(run / "fits.csv")["parameter"]) == ["mu", "mu"]


@pytest.mark.parametrize("lose", ["manifest_key", "manifest_and_protocol"])
def test_varied_names_without_the_manifest_key(tmp_path: Path, lose: str) -> None:
    """From protocol.yaml's vary section, else from summary.csv's dotted columns."""
    run = make_run(tmp_path / "run", manifest_varied=False)
    if lose == "manifest_and_protocol":
        (run / "manifest.json").unlink()
        (run / "protocol.yaml").unlink()
    view = S.load_view(run)
    assert (view.swept, view.varied, view.measures) == (["mu"], VARIED, MEASURES)


# -- sensitivity.csv ------------------------------------------------------------------------


def _rho(frame: pd.DataFrame, measure: str, parameter: str, scope: str = "pooled") -> pd.Series:
    sel = frame[
        (frame["scope"] == scope)
        & (frame["measure"] == measure)
        & (frame["parameter"] == parameter)
    ]
    return sel["rho"]


def test_sensitivity_finds_the_driver_and_not_the_noise(reported) -> None:
    run, _ = reported
    sens = pd.read_csv(run / "sensitivity.csv")
    assert list(sens.columns) == [
        "scope",
        "mu",
        "measure",
        "parameter",
        "n",
        "rho",
        "p_value",
        "prcc",
    ]
    assert len(sens) == (1 + len(MUS)) * len(MEASURES) * len(VARIED)
    assert float(_rho(sens, "peak_N", FRICTION).iloc[0]) > 0.99
    assert abs(float(_rho(sens, "peak_N", X).iloc[0])) < 0.15
    assert float(_rho(sens, "hold_deg", X).iloc[0]) < -0.99
    assert abs(float(_rho(sens, "hold_deg", FRICTION).iloc[0])) < 0.15
    assert (_rho(sens, "peak_N", FRICTION, "point") > 0.99).all()
    assert (_rho(sens, "peak_N", X, "point").abs() < 0.25).all()


def test_per_point_rho_is_scipys_spearman(reported) -> None:
    run, _ = reported
    sens = pd.read_csv(run / "sensitivity.csv")
    done = _completed()
    for _, row in sens[sens["scope"] == "point"].iterrows():
        here = done[done["mu"] == row["mu"]]
        ref = scipy_stats.spearmanr(here[row["parameter"]], here[row["measure"]])
        assert_allclose([row["rho"], row["p_value"]], [ref.statistic, ref.pvalue], rtol=1e-9)
        assert row["n"] == len(here)


def test_pooled_rho_ranks_within_points() -> None:
    """mu dominates peak_N across points; ranking within each point keeps the friction's rho
    near 1, where Spearman on the raw pooled values sees mostly mu."""
    done = _completed()
    pooled = R.sensitivity_frame(done, ["mu"], VARIED, ["peak_N"])
    raw = scipy_stats.spearmanr(done[FRICTION], done["peak_N"]).statistic
    assert raw < 0.8 and float(_rho(pooled, "peak_N", FRICTION).iloc[0]) > 0.99


def test_p_values_only_for_independent_trials(tmp_path: Path) -> None:
    """Common draws share one rig across points: no pooled p-value; independent draws: one."""
    common = R.sensitivity_frame(_completed(), ["mu"], VARIED, MEASURES)
    assert common.loc[common["scope"] == "pooled", "p_value"].isna().all()
    assert common.loc[common["scope"] == "point", "p_value"].notna().all()
    frame = pd.DataFrame(_rows(common=False))
    separate = R.sensitivity_frame(frame[frame["status"] == "completed"], ["mu"], VARIED, MEASURES)
    assert separate["p_value"].notna().all()
    repeated = pd.concat([_completed(), _completed()])  # every draw run twice
    assert R.sensitivity_frame(repeated, ["mu"], VARIED, MEASURES)["p_value"].isna().all()


def test_prcc_removes_a_borrowed_effect() -> None:
    """b tracks a (drawn correlated), y depends on a alone: rho(b, y) is high, PRCC(b) is ~0;
    PRCC equals the inverse-correlation-matrix formula on the ranks."""
    rng = np.random.default_rng(1)
    a = rng.uniform(0, 1, 400)
    b = a + rng.normal(0, 0.15, 400)
    c = rng.uniform(0, 1, 400)
    y = np.exp(2 * a) + 0.1 * c + rng.normal(0, 0.05, 400)
    frame = pd.DataFrame(
        {"trial": range(400), "status": "completed", "a": a, "b": b, "c": c, "y": y}
    )
    sens = R.sensitivity_frame(frame, [], ["a", "b", "c"], ["y"]).set_index("parameter")
    assert sens.loc["b", "rho"] > 0.8 and abs(sens.loc["b", "prcc"]) < 0.15
    assert sens.loc["a", "prcc"] > 0.9
    ranks = np.column_stack([scipy_stats.rankdata(v) for v in (a, b, c, y)])
    inv = np.linalg.inv(np.corrcoef(ranks.T))
    ref = [-inv[j, 3] / math.sqrt(inv[j, j] * inv[3, 3]) for j in range(3)]
    assert_allclose(sens.loc[["a", "b", "c"], "prcc"], ref, rtol=1e-9)
    ref_rho = [scipy_stats.spearmanr(v, y).statistic for v in (a, b, c)]
    assert_allclose(sens.loc[["a", "b", "c"], "rho"], ref_rho, rtol=1e-9)  # one point: plain rho


def test_constant_or_tiny_inputs_give_nan_not_errors() -> None:
    frame = pd.DataFrame({"trial": [0, 1], "status": "completed", "a": [1.0, 2.0], "y": [3.0, 4.0]})
    sens = R.sensitivity_frame(frame, [], ["a"], ["y"])
    assert sens[["rho", "p_value", "prcc"]].isna().all(axis=None)
    flat = pd.DataFrame(
        {"trial": range(5), "status": "completed", "a": [1.0] * 5, "y": [1.0, 2, 3, 4, 5]}
    )
    assert R.sensitivity_frame(flat, [], ["a"], ["y"])["rho"].isna().all()


# -- figures and pages ----------------------------------------------------------------------


def test_band_on_the_fit_figure_spans_p5_to_p95(reported) -> None:
    from matplotlib.collections import PolyCollection

    from softgrip_lab.report import figures, pdf

    figures.use_agg()
    run, _ = reported
    view = S.load_view(run)
    stats = S.stats_frame(view.summary, view.swept, view.measures)
    fits = S.fits_frame(view.summary, view.swept, view.measures)
    spread = R.spread_frame(view.summary, view.swept, view.measures)
    pages = pdf.build_pages(
        view,
        stats,
        fits,
        (spread, R.sensitivity_frame(view.summary, view.swept, view.varied, view.measures)),
    )
    try:
        fig = next(p.fig for p in pages if p.png == "fit_peak_N_vs_mu.png")
        band = [
            c
            for c in fig.axes[0].collections
            if isinstance(c, PolyCollection) and c.get_label() == "5th–95th percentile"
        ]
        assert len(band) == 1
        xy = band[0].get_paths()[0].vertices
        mine = spread[spread["measure"] == "peak_N"]
        for mu, p5, p95 in mine[["mu", "p5", "p95"]].itertuples(index=False):
            ys = xy[np.isclose(xy[:, 0], mu), 1]
            assert np.isclose(ys, p5).any() and np.isclose(ys, p95).any(), (mu, ys)
        texts = " ".join(
            t.get_text() for p in pages for t in p.fig.findobj(lambda a: hasattr(a, "get_text"))
        )
        for title in (
            "Spread per sweep point",
            "Sensitivity to the varied parameters",
            "Sensitivity per sweep point",
            "varied",
        ):
            assert title in texts, title
    finally:
        pdf.close_all(pages)


def test_report_files(reported) -> None:
    from test_report_synthetic import check_png

    run, notes = reported
    assert not any("could not draw" in n for n in notes), notes
    for name in ("fit_peak_N_vs_mu.png", "sensitivity_peak_N.png", "sensitivity_hold_deg.png"):
        check_png(run / "figures" / name)
    assert (run / "report.pdf").stat().st_size > 20_000


def test_no_vary_no_robustness_files(tmp_path: Path) -> None:
    run = make_run(tmp_path / "run")
    summary = pd.read_csv(run / "summary.csv").drop(columns=["sample", *VARIED])
    summary.to_csv(run / "summary.csv", index=False)
    manifest = json.loads((run / "manifest.json").read_text())
    del manifest["varied"]
    (run / "manifest.json").write_text(json.dumps(manifest))
    (run / "protocol.yaml").write_text(
        PROTOCOL.split("vary:")[0] + PROTOCOL.split("object.x_mm:")[1].split("\n", 1)[1]
    )
    write_reports(run)
    assert (run / "stats.csv").is_file()
    assert not (run / "spread.csv").exists() and not (run / "sensitivity.csv").exists()
    assert not list((run / "figures").glob("sensitivity_*.png"))


def test_rows_rebuilt_from_events_carry_the_draws(tmp_path: Path) -> None:
    """Killed before summary.csv: each trial's draws come back from its trial_start event."""
    writer = RunWriter(tmp_path / "run")
    writer.write_protocol(PROTOCOL)
    writer.start_manifest(RunManifest(protocol="robust", swept=["mu"], varied=VARIED, n_trials=3))
    for i in range(3):
        with writer.trial(i, ["t_s"]) as tw:
            tw.event(
                "trial_start",
                0.0,
                trial=i,
                repeat=0,
                sample=i,
                values={"mu": 0.0},
                varied={FRICTION: 0.2 + 0.01 * i, X: -1.0 * i},
            )
            tw.append([0.0])
            tw.event("trial_end", 1.0, status="completed", reason=None)
    view = S.load_view(tmp_path / "run")
    assert list(view.summary["sample"]) == [0, 1, 2]
    assert_allclose(view.summary[FRICTION], [0.2, 0.21, 0.22])
    assert_allclose(view.summary[X], [0.0, -1.0, -2.0])
    assert view.measures == MEASURES
