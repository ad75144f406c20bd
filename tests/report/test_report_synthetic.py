"""Report tables and pages on a small synthetic run directory, against hand computations.

The run (written with RunWriter, as the runner writes one) sweeps mu over 0, 1, 2 with three
repeats; two measures, peak_N and hold_deg. Trial 5 and 7 failed (7 still carries values, which
must not count), trial 8 was aborted, and trial 2 has no hold_deg value.
"""

from __future__ import annotations

import json
import math
import re
import shutil
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from softgrip_lab.core.columns import SAMPLE_COLUMNS
from softgrip_lab.core.errors import ConfigError
from softgrip_lab.data.manifest import RigRecord, RunManifest
from softgrip_lab.data.summary import summary_columns
from softgrip_lab.data.writer import RunWriter
from softgrip_lab.report import stats as S
from softgrip_lab.report import stats_table, write_reports

PROTOCOL = """\
name: synth
description: Synthetic run for the report tests.
parameters:
  mu: 0
sweep:
  grid:
    mu: [0, 1, 2]
  repeats: 3
steps:
  - kind: ramp
    finger: F1
    slope_deg_s: 4
  - kind: wait_for_contact
    finger: F1
    timeout_s: 60
    then_mu: ${mu}
  - kind: ramp
    finger: F2
    slope_deg_s: 4
  - kind: wait_for_contact
    finger: F2
    timeout_s: 60
    then_mu: ${mu}
  - kind: wait
    id: settle
    duration_s: 1
  - kind: pull
    id: pull
    axis: -Y
    speed_mm_s: 50
    distance_mm: 50
  - kind: release
    finger: both
measures:
  peak_N:
    signal: F_N
    reduce: max
    from: {step: pull}
    to: {step: pull, edge: end}
  hold_deg:
    signal: F1_y_deg
    reduce: mean
    from: {step: settle}
    to: {step: settle, edge: end}
"""

LONG_REASON = (
    "release: the valve driver reported an over-pressure, venting both fingers, "
    "and the arm stopped; see events.jsonl for the timeline of the failure"
)
NAN = math.nan
# trial: (mu, repeat, status, reason, peak_N, hold_deg)
TRIALS = {
    0: (0.0, 0, "completed", "", 1.0, 10.0),
    1: (0.0, 1, "completed", "", 2.0, 20.0),
    2: (0.0, 2, "completed", "", 3.0, NAN),
    3: (1.0, 0, "completed", "", 2.0, 30.0),
    4: (1.0, 1, "completed", "", 4.0, 50.0),
    5: (1.0, 2, "failed", "wait_for_contact: no contact on F2 within timeout_s = 60 s", NAN, NAN),
    6: (2.0, 0, "completed", "", 5.0, 40.0),
    7: (2.0, 1, "failed", LONG_REASON, 100.0, 100.0),
    8: (2.0, 2, "aborted", "the trial did not finish (no trial_end event)", NAN, NAN),
}
MEASURES = ["peak_N", "hold_deg"]
# step index: (start, end) in trial time (s); contacts F1 at 1.0, F2 at 2.0
SCHEDULE = [(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 2.0), (2.0, 3.0), (3.0, 4.0), (4.0, 4.0)]
KINDS = ["ramp", "wait_for_contact", "ramp", "wait_for_contact", "wait", "pull", "release"]
IDS = [None, None, None, None, "settle", "pull", None]
T_END = {5: 1.5, 8: 2.5}  # failed at 1.5 s; aborted (killed) at 2.5 s


def _clock() -> datetime:
    return datetime(2024, 5, 1, 12, 0, 0, tzinfo=UTC)


def _sample(t: float, peak: float, hold: float) -> list[object]:
    """One samples.csv row: F_N = peak at 3.5 s, peak/2 elsewhere in the pull, F1_y = hold in the
    settle window (so the package's measures give back the summary's numbers)."""
    f1_force, f2_force = t >= 1.0, t >= 2.0
    y1 = hold if 2.0 <= t <= 3.0 else 4.0 * min(t, 1.0)
    f_n = (peak if abs(t - 3.5) < 1e-9 else 0.5 * peak) if 3.0 <= t <= 4.0 else 0.0
    row = {
        "t_s": t,
        "step": sum(1 for s, _ in SCHEDULE if s <= t) - 1,
        "F1_ref_deg": 4.0 * min(t, 1.0) + 2.0,
        "F1_y_deg": y1,
        "F1_error_deg": 2.0 - 0.1 * t,
        "F1_duty_pct": 20.0 + 10.0 * t,
        "F1_mode": "force" if f1_force else "tracking",
        "F1_contact": int(f1_force),
        "F2_ref_deg": 4.0 * max(0.0, min(t, 2.0) - 1.0),
        "F2_y_deg": 3.0 * max(0.0, t - 1.0),
        "F2_error_deg": 1.0,
        "F2_duty_pct": 25.0 if t >= 1.0 else 0.0,
        "F2_mode": "force" if f2_force else ("tracking" if t >= 1.0 else "idle"),
        "F2_contact": int(f2_force),
        "Fx_N": 0.01 * f_n,
        "Fy_N": -f_n,
        "Fz_N": 0.0,
        "F_N": f_n,
        "arm_y_mm": 0.0,
        "obj_x_mm": NAN,
        "obj_y_mm": NAN,
        "obj_disp_mm": NAN,
    }
    return [row[c] for c in SAMPLE_COLUMNS]


def _write_trial(writer: RunWriter, index: int, truncate: bool = False) -> None:
    """One trial's samples and events; ``truncate``: cut as by kill -9 (half a line each)."""
    mu, repeat, status, reason, peak, hold = TRIALS[index]
    t_end = T_END.get(index, 4.5)
    with writer.trial(index, SAMPLE_COLUMNS) as tw:
        tw.event("trial_start", 0.0, trial=index, repeat=repeat, seed=index, values={"mu": mu})
        for k in range(round(t_end * 10) + 1):
            tw.append(_sample(round(k * 0.1, 10), peak, hold))
        for i, ((t0, t1), kind, sid) in enumerate(zip(SCHEDULE, KINDS, IDS)):
            if t0 > t_end:
                break
            tw.event("step_start", t0, index=i, kind=kind, id=sid)
            if i in (1, 3) and t1 <= t_end:
                tw.event("contact", t1, finger="F1" if i == 1 else "F2", y_con_deg=4.0, mu=mu)
            if t1 <= t_end:
                tw.event("step_end", t1, index=i, kind=kind, id=sid)
        if not truncate:
            tw.event("trial_end", t_end, status=status, reason=reason or None)
    if truncate:
        folder = writer.dir / "trials" / f"{index:03d}"
        with open(folder / "samples.csv", "a", encoding="utf-8") as fh:
            fh.write("2.6,4,5.0,3")  # no newline: the reader drops it
        with open(folder / "events.jsonl", "a", encoding="utf-8") as fh:
            fh.write('{"t_s": 2.6, "event": "ste')


def _summary_rows(indexes) -> list[dict[str, object]]:
    rows = []
    for i in indexes:
        mu, repeat, status, reason, peak, hold = TRIALS[i]
        rows.append(
            {
                "trial": i,
                "repeat": repeat,
                "mu": mu,
                "status": status,
                "reason": reason,
                "peak_N": None if math.isnan(peak) else peak,
                "hold_deg": None if math.isnan(hold) else hold,
            }
        )
    return rows


def make_run(run_dir: Path, partial: str | None = None) -> Path:
    """The synthetic run; ``partial``: None (finished), "no_summary" (killed in trial 8 before
    any summary), "stale_summary" (killed in trial 8; summary.csv lists trials 0-7)."""
    writer = RunWriter(run_dir, utcnow=_clock)
    writer.write_protocol(PROTOCOL)
    writer.start_manifest(
        RunManifest(
            protocol="synth",
            protocol_path="synth.yaml",
            protocol_sha256="ab" * 32,
            rig=RigRecord(name="synthetic", Ts_s=0.1, clock="simulated"),
            seed=7,
            version="0.1.0",
            parameters={"mu": 0},
            swept=["mu"],
            n_trials=9,
        )
    )
    for i in TRIALS:
        _write_trial(writer, i, truncate=partial is not None and i == 8)
    columns = summary_columns(["mu"], MEASURES)
    if partial is None:
        writer.write_summary(_summary_rows(TRIALS), columns)
        writer.finish("failed", "3 of 9 trials did not complete", trials_done=9)
    elif partial == "stale_summary":
        writer.write_summary(_summary_rows(range(8)), columns)
    return run_dir


@pytest.fixture
def run(tmp_path: Path) -> Path:
    """A fresh synthetic run, for tests that change it."""
    return make_run(tmp_path / "run")


@pytest.fixture(scope="module")
def reported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    """One synthetic run with its report written once, for the tests that only read it."""
    run_dir = make_run(tmp_path_factory.mktemp("reported") / "run")
    return run_dir, write_reports(run_dir)


@pytest.fixture
def reported_copy(reported: tuple[Path, list[str]], tmp_path: Path) -> Path:
    """A copy of the reported run, for tests that write its report again."""
    return Path(shutil.copytree(reported[0], tmp_path / "run"))


# -- hand computations -----------------------------------------------------------------------

EXPECTED_STATS = pd.DataFrame(
    [
        # mu, measure, n, mean, std, min, max, n_failed
        (0.0, "peak_N", 3, 2.0, 1.0, 1.0, 3.0, 0),
        (0.0, "hold_deg", 2, 15.0, math.sqrt(50.0), 10.0, 20.0, 0),
        (1.0, "peak_N", 2, 3.0, math.sqrt(2.0), 2.0, 4.0, 1),
        (1.0, "hold_deg", 2, 40.0, math.sqrt(200.0), 30.0, 50.0, 1),
        (2.0, "peak_N", 1, 5.0, NAN, 5.0, 5.0, 2),
        (2.0, "hold_deg", 1, 40.0, NAN, 40.0, 40.0, 2),
    ],
    columns=["mu", "measure", "n", "mean", "std", "min", "max", "n_failed"],
)
# completed trials with finite values only
FIT_XY = {
    "peak_N": ([0, 0, 0, 1, 1, 2], [1.0, 2.0, 3.0, 2.0, 4.0, 5.0]),
    "hold_deg": ([0, 0, 1, 1, 2], [10.0, 20.0, 30.0, 50.0, 40.0]),
}


def _check_stats(frame: pd.DataFrame) -> None:
    assert list(frame.columns) == list(EXPECTED_STATS.columns)
    assert list(frame["measure"]) == list(EXPECTED_STATS["measure"])
    for col in ("mu", "n", "n_failed"):
        assert list(frame[col].astype(float)) == list(EXPECTED_STATS[col].astype(float)), col
    for col in ("mean", "std", "min", "max"):
        assert_allclose(
            frame[col].astype(float), EXPECTED_STATS[col], rtol=1e-12, equal_nan=True, err_msg=col
        )


def _check_fits(frame: pd.DataFrame) -> None:
    from scipy import stats as scipy_stats

    assert list(frame.columns) == ["measure", "parameter", "slope", "intercept", "r2", "n"]
    assert list(frame["measure"]) == MEASURES
    assert set(frame["parameter"]) == {"mu"}
    for _, row in frame.iterrows():
        x, y = (np.array(v, dtype=float) for v in FIT_XY[row["measure"]])
        slope, intercept = np.polyfit(x, y, 1)
        lr = scipy_stats.linregress(x, y)
        assert_allclose([row["slope"], row["intercept"]], [slope, intercept], rtol=1e-10)
        assert_allclose(row["r2"], lr.rvalue**2, rtol=1e-10)
        assert int(row["n"]) == len(x)


# -- tables ----------------------------------------------------------------------------------


def test_stats_csv_matches_hand_computation(reported) -> None:
    run, _ = reported
    _check_stats(pd.read_csv(run / "stats.csv"))


def test_stats_table_is_what_stats_csv_holds(reported) -> None:
    run, _ = reported
    table = stats_table(run)
    _check_stats(table)
    on_disk = pd.read_csv(run / "stats.csv")
    assert_allclose(on_disk["mean"], table["mean"], rtol=0, equal_nan=True)
    assert_allclose(on_disk["std"], table["std"], rtol=0, equal_nan=True)


def test_fits_csv_matches_polyfit_and_linregress(reported) -> None:
    run, _ = reported
    _check_fits(pd.read_csv(run / "fits.csv"))


def test_failed_trials_values_do_not_count(reported) -> None:
    """Trial 7 failed with peak_N = 100: no mean, max or fit may see it."""
    run, _ = reported
    stats = pd.read_csv(run / "stats.csv")
    assert stats["max"].max() < 100
    fits = pd.read_csv(run / "fits.csv")
    assert (fits["n"] < 7).all()


@pytest.mark.parametrize("partial", ["no_summary", "stale_summary"])
@pytest.mark.slow
def test_killed_run_gives_the_same_tables(tmp_path: Path, partial: str) -> None:
    """Killed during trial 8 (truncated samples and events, manifest 'running'): the tables are
    the finished run's, trial 8 counts as aborted, and the notes say what happened."""
    run = make_run(tmp_path / "run", partial)
    notes = write_reports(run)
    _check_stats(pd.read_csv(run / "stats.csv"))
    _check_fits(pd.read_csv(run / "fits.csv"))
    text = "\n".join(notes)
    assert "running" in text
    assert "trial 8 did not finish" in text
    if partial == "no_summary":
        assert "summary.csv is missing" in text
    else:
        assert "8" in text and "not in summary.csv" in text
    assert not any("could not draw" in n for n in notes), notes
    assert (run / "report.pdf").stat().st_size > 10_000
    view = S.load_view(run)
    row = view.summary[view.summary["trial"] == 8].iloc[0]
    assert row["status"] == "aborted" and row["mu"] == 2.0 and row["repeat"] == 2


def test_summary_rebuilt_from_events_recomputes_measures(tmp_path: Path) -> None:
    """Without summary.csv, every trial's row comes from its events and samples."""
    view = S.load_view(make_run(tmp_path / "run", "no_summary"))
    s = view.summary.set_index("trial")
    for i, (mu, repeat, status, _, peak, hold) in TRIALS.items():
        assert s.loc[i, "mu"] == mu and s.loc[i, "repeat"] == repeat
        assert s.loc[i, "status"] == status
        if status == "completed":
            assert_allclose(
                [s.loc[i, "peak_N"], s.loc[i, "hold_deg"]], [peak, hold], equal_nan=True
            )


def test_no_sweep_is_one_point() -> None:
    summary = pd.DataFrame(
        {
            "trial": [0, 1, 2],
            "status": ["completed", "completed", "failed"],
            "m": [1.0, 3.0, 50.0],
            "reason": ["", "", "x"],
        }
    )
    frame = S.stats_frame(summary, [], ["m"])
    assert list(frame.columns) == ["measure", "n", "mean", "std", "min", "max", "n_failed"]
    assert frame.to_dict("records") == [
        {
            "measure": "m",
            "n": 2,
            "mean": 2.0,
            "std": math.sqrt(2.0),
            "min": 1.0,
            "max": 3.0,
            "n_failed": 1,
        }
    ]
    assert S.fits_frame(summary, [], ["m"]).empty


@pytest.mark.parametrize("seed", range(5))
def test_linear_fit_against_linregress(seed: int) -> None:
    from scipy import stats as scipy_stats

    rng = np.random.default_rng(seed)
    x = rng.integers(0, 6, size=25).astype(float)
    y = 0.3 * x + rng.normal(0, 0.2, size=25)
    y[3] = np.nan  # dropped, as a completed trial without a value
    fit = S.linear_fit(x, y)
    keep = np.isfinite(y)
    lr = scipy_stats.linregress(x[keep], y[keep])
    assert_allclose(
        [fit["slope"], fit["intercept"], fit["r2"]],
        [lr.slope, lr.intercept, lr.rvalue**2],
        rtol=1e-10,
    )
    assert fit["n"] == 24


def test_linear_fit_degenerate_cases() -> None:
    assert math.isnan(S.linear_fit(np.array([1.0]), np.array([2.0]))["slope"])
    same_x = S.linear_fit(np.array([2.0, 2.0, 2.0]), np.array([1.0, 2.0, 3.0]))
    assert math.isnan(same_x["slope"]) and same_x["n"] == 3
    flat = S.linear_fit(np.array([0.0, 1.0, 2.0]), np.array([4.0, 4.0, 4.0]))
    assert flat["slope"] == 0.0 and flat["intercept"] == 4.0 and math.isnan(flat["r2"])


def test_text_parameter_has_stats_but_no_fit() -> None:
    summary = pd.DataFrame(
        {
            "trial": [0, 1, 2, 3],
            "obj": ["cyl", "cyl", "box", "box"],
            "status": ["completed"] * 4,
            "m": [1.0, 2.0, 3.0, 5.0],
            "reason": [""] * 4,
        }
    )
    stats = S.stats_frame(summary, ["obj"], ["m"])
    assert list(stats["obj"]) == ["cyl", "box"]  # the grid's order, not sorted
    assert_allclose(stats["mean"], [1.5, 4.0])
    assert S.fits_frame(summary, ["obj"], ["m"]).empty


# -- the PDF and PNGs -------------------------------------------------------------------------


def pdf_page_count(path: Path) -> int:
    """Page objects in a PDF written by matplotlib (uncompressed object dictionaries)."""
    return len(re.findall(rb"/Type\s*/Page(?![A-Za-z])", path.read_bytes()))


def check_png(path: Path) -> tuple[int, int]:
    """A real, non-trivial PNG: magic bytes, > 5 kB, decodable; returns (height, width)."""
    import matplotlib.image as mpimg

    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    assert len(data) > 5_000, (path, len(data))
    image = mpimg.imread(path)
    assert image.ndim == 3 and image.shape[2] in (3, 4) and min(image.shape[:2]) > 300, image.shape
    assert float(image[..., :3].std()) > 0.01  # not a blank canvas
    return image.shape[0], image.shape[1]


def test_report_pages_and_figures(reported) -> None:
    run, notes = reported
    # the one completed trial without a hold value (it wrote no measure_warning: no reason)
    assert notes == ["measure hold_deg: no value in 1 completed trial(s) (first: trial 2)"]
    assert not any("could not draw" in n for n in notes), notes
    # title with stats, 2 fits (2 measures x mu), time series, failed trials; no triangle: no CDF
    assert pdf_page_count(run / "report.pdf") == 5
    pngs = sorted(p.name for p in (run / "figures").iterdir())
    # representative: first completed trial at the largest mu (2) is trial 6
    assert pngs == ["fit_hold_deg_vs_mu.png", "fit_peak_N_vs_mu.png", "timeseries_trial_006.png"]
    shapes = {name: check_png(run / "figures" / name) for name in pngs}
    h, w = shapes["timeseries_trial_006.png"]
    assert h > w  # stacked panels: a portrait page
    assert not list(run.glob(".*.tmp")) and not list((run / "figures").glob(".*.tmp"))


def test_page_contents(reported) -> None:
    """The pages in order, with the text the issue asks for."""
    from softgrip_lab.report import figures, pdf

    figures.use_agg()
    view = S.load_view(reported[0])
    stats = S.stats_frame(view.summary, view.swept, view.measures)
    fits = S.fits_frame(view.summary, view.swept, view.measures)
    pages = pdf.build_pages(view, stats, fits)
    try:
        texts = [
            " ".join(t.get_text() for t in p.fig.findobj(lambda a: hasattr(a, "get_text")))
            for p in pages
        ]
        assert [p.png for p in pages] == [
            None,
            "fit_peak_N_vs_mu.png",
            "fit_hold_deg_vs_mu.png",
            "timeseries_trial_006.png",
            None,
        ]
        title = texts[0]
        for needle in (
            "synth",
            "Synthetic run for the report tests.",
            "synthetic",
            "failed",
            "3 of 9 trials did not complete",
            "2024-05-01T12:00:00.000Z",
            "ab" * 32,
            "0.1.0",
            "peak_N",
            "hold_deg",
            "n_failed",
        ):
            assert needle in title, needle
        fit = pages[1].fig.axes[0]
        assert "(N)" in fit.get_ylabel() and "μ" in fit.get_xlabel()
        dashed = [ln for ln in fit.get_lines() if ln.get_linestyle() == "--"]
        assert len(dashed) == 1
        slope = np.polyfit(*FIT_XY["peak_N"], 1)[0]
        xs, ys = dashed[0].get_data()
        assert_allclose((ys[1] - ys[0]) / (xs[1] - xs[0]), slope, rtol=1e-10)
        assert "R²" in texts[1]
        ts = pages[3].fig
        assert len(ts.axes) == 5
        assert "trial 6" in texts[3].lower() and "largest mu = 2" in texts[3]
        units = [ax.get_ylabel() for ax in ts.axes]
        assert all("(" in u and ")" in u for u in units), units
        assert "(deg)" in units[0] and "(%)" in units[2] and "(N)" in units[3]
        contact_lines = [ln for ln in ts.axes[0].get_lines() if ln.get_linestyle() == "--"]
        assert sorted(ln.get_xdata()[0] for ln in contact_lines) == [1.0, 2.0]
        failed = texts[4]
        for needle in ("5", "7", "8", "aborted", "over-pressure", "no contact on F2"):
            assert needle in failed, needle
    finally:
        pdf.close_all(pages)


@pytest.mark.slow
def test_all_completed_says_so(tmp_path: Path) -> None:
    run = make_run(tmp_path / "run")
    summary = pd.read_csv(run / "summary.csv")
    summary = summary[summary["status"] == "completed"]
    summary.to_csv(run / "summary.csv", index=False)
    for i in (5, 7, 8):
        for f in (run / "trials" / f"{i:03d}").iterdir():
            f.unlink()
        (run / "trials" / f"{i:03d}").rmdir()
    manifest = json.loads((run / "manifest.json").read_text())
    manifest.update(status="completed", reason=None, n_trials=6)
    (run / "manifest.json").write_text(json.dumps(manifest))
    from softgrip_lab.report import figures, pages

    figures.use_agg()
    page = pages.failed_pages(S.failed_trials(S.load_view(run).summary, ["mu"]))
    text = " ".join(t.get_text() for t in page[0].texts)
    assert "All trials completed." in text
    write_reports(run)
    assert pdf_page_count(run / "report.pdf") == 5


@pytest.mark.slow
def test_pdf_replaced_atomically(reported_copy: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A report that fails half-way leaves the previous report.pdf untouched, and no temp file."""
    from softgrip_lab.report import pdf

    run = reported_copy
    assert (run / "report.pdf").is_file()
    before = (run / "report.pdf").read_bytes()
    real_build = pdf.build_pages

    def failing_last_page(*args, **kwargs):
        pages = real_build(*args, **kwargs)

        def disk_full(*a, **k):
            raise OSError("disk full")

        pages[-1].fig.savefig = disk_full  # the last page: earlier pages are already written
        return pages

    monkeypatch.setattr(pdf, "build_pages", failing_last_page)
    with pytest.raises(OSError, match="disk full"):
        write_reports(run)
    assert (run / "report.pdf").read_bytes() == before
    assert not [p.name for p in run.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.slow
def test_rerun_replaces_stale_figures(reported_copy: Path) -> None:
    run = reported_copy
    stale = run / "figures" / "timeseries_trial_003.png"
    stale.write_bytes((run / "figures" / "timeseries_trial_006.png").read_bytes())
    mine = run / "figures" / "my_own_plot.png"
    mine.write_bytes(b"not ours")
    write_reports(run)
    assert not stale.exists()
    assert mine.read_bytes() == b"not ours"


# -- partial and odd run directories ----------------------------------------------------------


def test_trial_without_data_is_noted(run: Path) -> None:
    """The representative trial has an empty samples.csv: a page says so, nothing raises."""
    (run / "trials" / "006" / "samples.csv").write_text(",".join(SAMPLE_COLUMNS) + "\n")
    (run / "trials" / "006" / "events.jsonl").unlink()
    notes = write_reports(run)
    assert "trial 6 has no data (samples.csv has no rows)" in notes
    assert any("representative" in n for n in notes)
    assert pdf_page_count(run / "report.pdf") == 5, notes
    assert not (run / "figures" / "timeseries_trial_006.png").exists()


def test_manifest_only(tmp_path: Path) -> None:
    """Killed before the first trial wrote anything."""
    writer = RunWriter(tmp_path / "run", utcnow=_clock)
    writer.write_protocol(PROTOCOL)
    writer.start_manifest(RunManifest(protocol="synth", swept=["mu"], n_trials=9))
    notes = write_reports(tmp_path / "run")
    assert "0 of 9 trials have data; the rest never started" in notes
    assert "no completed trial: no fit figures" in notes
    assert pdf_page_count(tmp_path / "run" / "report.pdf") == 2  # title, failed table
    assert pd.read_csv(tmp_path / "run" / "stats.csv").empty


@pytest.mark.slow
def test_missing_manifest_and_protocol(run: Path) -> None:
    """summary.csv alone still gives the tables: its layout names the swept parameters."""
    (run / "manifest.json").unlink()
    (run / "protocol.yaml").unlink()
    notes = write_reports(run)
    assert any("manifest.json is missing" in n for n in notes)
    assert any("protocol.yaml is missing" in n for n in notes)
    _check_stats(pd.read_csv(run / "stats.csv"))
    _check_fits(pd.read_csv(run / "fits.csv"))
    assert pdf_page_count(run / "report.pdf") == 5


def test_missing_manifest_protocol_and_summary(run: Path) -> None:
    """Only trials/: rows (values, status) from the events; no protocol, so no measures."""
    for name in ("manifest.json", "protocol.yaml", "summary.csv"):
        (run / name).unlink()
    notes = write_reports(run)
    assert any("summary.csv is missing" in n for n in notes)
    view = S.load_view(run)
    assert view.swept == ["mu"]  # from the trial_start events
    assert list(view.summary["status"]) == [t[2] for t in TRIALS.values()]
    assert list(view.summary["mu"]) == [t[0] for t in TRIALS.values()]
    assert "the protocol names no measure: no fit figures" in notes
    assert pd.read_csv(run / "stats.csv").empty  # no protocol: no measure names
    assert pdf_page_count(run / "report.pdf") == 3  # title, time series, failed trials


def test_a_corrupt_event_line_is_an_error_located_and_no_report_rests_on_it(run: Path) -> None:
    path = run / "trials" / "006" / "events.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text(lines[0] + "{broken\n" + "".join(lines[1:]))
    with pytest.raises(ConfigError, match=r"events\.jsonl:2:"):
        write_reports(run)
    assert not (run / "report.pdf").exists()


def test_not_a_run_directory(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not a run directory"):
        write_reports(tmp_path)
    with pytest.raises(ConfigError, match="not a run directory"):
        write_reports(tmp_path / "nope")


def test_protocol_with_unknown_step_kind_still_reports(tmp_path: Path) -> None:
    """A plugin step kind not installed where the report runs: the rows still come from the
    events, the measures are not recomputed, and the notes say so."""
    run = make_run(tmp_path / "run", "no_summary")
    text = (run / "protocol.yaml").read_text().replace("kind: release", "kind: my_plugin_step")
    (run / "protocol.yaml").write_text(text)
    notes = write_reports(run)
    assert any(n.startswith("protocol.yaml does not load here") for n in notes), notes
    stats = pd.read_csv(run / "stats.csv")
    assert list(stats["n"]) == [0] * 6 and list(stats["n_failed"]) == [0, 0, 1, 1, 2, 2]
    assert pdf_page_count(run / "report.pdf") == 5
