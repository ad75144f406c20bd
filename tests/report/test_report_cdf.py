"""The CDF page's data: triangle windows, |e_t| in tracking mode, the configured thresholds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from softgrip_lab.core.columns import SAMPLE_COLUMNS
from softgrip_lab.data.manifest import RunManifest
from softgrip_lab.data.writer import RunWriter
from softgrip_lab.report import stats as S
from softgrip_lab.report import write_reports

PROTOCOL = """\
name: tri
parameters:
  period_s: 2
fingers:
  F1: {e_tr_deg: 3.0}
steps:
  - kind: triangle
    id: tri_f1
    finger: F1
    amplitude_deg: 10
    period_s: ${period_s}
    cycles: 2
    delay_s: 0.5
    wait: false
  - kind: triangle
    id: tri_f2
    finger: F2
    amplitude_deg: 10
    period_s: 4
    cycles: 1
  - kind: ramp
    finger: both
    slope_deg_s: 4
    to_deg: 20
  - kind: wait
    duration_s: 1
measures:
  F1_p80:
    signal: F1_error_deg
    reduce: percentile
    q: 80
    abs: true
"""
STEP_STARTS = [0.0, 0.0, 3.0, 3.0]  # tri_f2 blocks for 4 s but the ramp starts at 3 s
T_LAST = 4.0


def _steps(values: dict) -> list[dict]:
    import yaml

    raw = yaml.safe_load(PROTOCOL)["steps"]
    return [S._resolve(s, values) for s in raw]


def _events(starts=STEP_STARTS) -> list[dict]:
    return [
        {"t_s": t, "event": "step_start", "index": i, "kind": "x"} for i, t in enumerate(starts)
    ]


def test_windows_start_after_delay_and_end_at_the_next_reference() -> None:
    windows = S.triangle_windows(_steps({"period_s": 2}), _events(), T_LAST)
    # F1: 0.5 + 2 x 2 s = 4.5 s, cut by the ramp at 3 s; F2: 0 to 4 s, cut by the ramp at 3 s
    assert windows == {"F1": [(0.5, 3.0)], "F2": [(0.0, 3.0)]}


def test_a_move_to_ends_the_triangle_of_the_finger_it_moves() -> None:
    steps = _steps({"period_s": 2})
    steps[2] = {"kind": "move_to", "finger": "F2", "bending_deg": 0, "slope_deg_s": 5}
    windows = S.triangle_windows(steps, _events(), T_LAST)
    # F2's triangle is cut at 3 s by the move_to; F1's runs on to the data end
    assert windows == {"F1": [(0.5, 4.0)], "F2": [(0.0, 3.0)]}


def test_windows_use_the_trial_values_and_the_data_end() -> None:
    # period 0.5 s: F1's two cycles end at 0.5 + 1.0 = 1.5 s, before the ramp
    windows = S.triangle_windows(_steps({"period_s": 0.5}), _events(), T_LAST)
    assert windows["F1"] == [(0.5, 1.5)]
    # a trial killed at 2 s: both windows end with the data; steps that never started don't cut
    windows = S.triangle_windows(_steps({"period_s": 2}), _events([0.0, 0.0]), 2.0)
    assert windows == {"F1": [(0.5, 2.0)], "F2": [(0.0, 2.0)]}


def _write_run(run_dir: Path, manifest_fingers: dict | None = None) -> dict[str, np.ndarray]:
    """Two completed trials and a failed one; returns the |e_t| the CDF must use, per finger."""
    writer = RunWriter(run_dir)
    writer.write_protocol(PROTOCOL)
    extra = {"fingers": manifest_fingers} if manifest_fingers else {}
    writer.start_manifest(RunManifest(protocol="tri", swept=[], n_trials=3, **extra))
    expected: dict[str, list[float]] = {"F1": [], "F2": []}
    for index, status in enumerate(["completed", "completed", "failed"]):
        with writer.trial(index, SAMPLE_COLUMNS) as tw:
            tw.event("trial_start", 0.0, trial=index, repeat=index, values={})
            for i, t in enumerate(STEP_STARTS):
                tw.event("step_start", t, index=i, kind="x", id=None)
            for k in range(41):
                t = round(0.1 * k, 10)
                row = dict.fromkeys(SAMPLE_COLUMNS, 0.0)
                row.update(t_s=t, step=0, F1_mode="tracking", F2_mode="tracking")
                # inside the windows: e = -(t + index) (F1), t / 2 (F2); outside: 99 (excluded)
                row["F1_error_deg"] = -(t + index) if 0.5 <= t < 3.0 else 99.0
                row["F2_error_deg"] = t / 2 if t < 3.0 else 99.0
                if index == 1 and 1.0 <= t < 1.5:
                    row["F2_mode"] = "force"  # not tracking: excluded
                    row["F2_error_deg"] = 55.0
                tw.append([row[c] for c in SAMPLE_COLUMNS])
                if status == "completed":
                    if 0.5 <= t < 3.0:
                        expected["F1"].append(t + index)
                    if t < 3.0 and not (index == 1 and 1.0 <= t < 1.5):
                        expected["F2"].append(t / 2)
            tw.event("trial_end", 4.0, status=status, reason=None if status == "completed" else "x")
    writer.write_summary(
        [
            {"trial": i, "repeat": i, "status": s, "reason": ""}
            for i, s in enumerate(["completed", "completed", "failed"])
        ],
        ["trial", "repeat", "status", "reason"],
    )
    writer.finish("failed", "1 of 3 trials did not complete")
    return {f: np.sort(np.array(v)) for f, v in expected.items()}


def test_abs_errors_of_completed_trials_in_tracking_mode(tmp_path: Path) -> None:
    expected = _write_run(tmp_path / "run")
    errors = S.triangle_abs_errors(S.load_view(tmp_path / "run"))
    for f in ("F1", "F2"):
        assert_allclose(np.sort(errors[f]), expected[f], rtol=1e-12)
    assert errors["F1"].size == 2 * 25 and errors["F2"].size == 2 * 30 - 5


def test_thresholds_manifest_then_protocol_then_rig_default(tmp_path: Path) -> None:
    _write_run(tmp_path / "a")
    values, sources = S.contact_thresholds(S.load_view(tmp_path / "a"))
    assert values == {"F1": 3.0, "F2": 4.71}
    assert sources == {"F1": "protocol", "F2": "rig default"}
    _write_run(tmp_path / "b", manifest_fingers={"F1": {"e_tr_deg": 3.5}, "F2": {"e_tr_deg": 5.0}})
    values, sources = S.contact_thresholds(S.load_view(tmp_path / "b"))
    assert values == {"F1": 3.5, "F2": 5.0} and set(sources.values()) == {"manifest"}


def test_cdf_page_marks_p80_and_thresholds(tmp_path: Path) -> None:
    from softgrip_lab.report import figures, pdf

    expected = _write_run(tmp_path / "run")
    notes = write_reports(tmp_path / "run")
    assert not any("could not draw" in n for n in notes), notes
    png = tmp_path / "run" / "figures" / "cdf_abs_error.png"
    assert png.stat().st_size > 5_000
    figures.use_agg()
    view = S.load_view(tmp_path / "run")
    pages = pdf._cdf_page(view)
    try:
        ax = pages[0].fig.axes[0]
        vlines = {
            ln.get_label(): ln.get_xdata()[0]
            for ln in ax.get_lines()
            if ln.get_linestyle() in ("--", ":")
        }
        p80 = {f: float(np.percentile(expected[f], 80)) for f in ("F1", "F2")}
        assert_allclose(vlines[f"F1: 80th percentile = {p80['F1']:.2f} deg"], p80["F1"])
        assert_allclose(vlines[f"F2: 80th percentile = {p80['F2']:.2f} deg"], p80["F2"])
        assert vlines["F1: $e_{tr,1}$ = 3.00 deg (protocol)"] == 3.0
        assert vlines["F2: $e_{tr,2}$ = 4.71 deg (rig default)"] == 4.71
        assert "(deg)" in ax.get_xlabel() and "(–)" in ax.get_ylabel()
    finally:
        pdf.close_all(pages)


def test_no_cdf_without_triangle(tmp_path: Path) -> None:
    _write_run(tmp_path / "run")
    text = (tmp_path / "run" / "protocol.yaml").read_text().replace("kind: triangle", "kind: ramp")
    (tmp_path / "run" / "protocol.yaml").write_text(text)
    assert not S.has_triangle(S.load_view(tmp_path / "run"))
    write_reports(tmp_path / "run")
    assert not (tmp_path / "run" / "figures" / "cdf_abs_error.png").exists()


@pytest.mark.parametrize("status", ["failed", "missing"])
def test_cdf_without_completed_tracking_data_is_noted(tmp_path: Path, status: str) -> None:
    _write_run(tmp_path / "run")
    summary = tmp_path / "run" / "summary.csv"
    if status == "missing":
        for i in range(3):
            (tmp_path / "run" / "trials" / f"{i:03d}" / "samples.csv").unlink()
    else:
        summary.write_text(summary.read_text().replace("completed", "failed"))
    notes = write_reports(tmp_path / "run")
    assert any("no CDF figure" in n for n in notes), notes
    assert not (tmp_path / "run" / "figures" / "cdf_abs_error.png").exists()
    assert (tmp_path / "run" / "report.pdf").is_file()
