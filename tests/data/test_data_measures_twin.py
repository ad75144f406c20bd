"""The reduces and event windows of issue 15 on the twin: examples/protocols/step_response_events
run through the real engine (``sglab run --no-report``), each measure checked against numpy on
the run's own samples.csv, forces.csv and events.jsonl."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from softgrip_lab.cli import cli

EXAMPLE = Path(__file__).resolve().parents[2] / "examples/protocols/step_response_events.yaml"


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("twin") / "run"
    result = CliRunner().invoke(cli, ["run", str(EXAMPLE), "--out", str(out), "-q", "--no-report"])
    assert result.exit_code == 0, result.output
    return out


def _summary(run: Path) -> pd.Series:
    return pd.read_csv(run / "summary.csv", keep_default_na=False).iloc[0]


def _events(run: Path) -> list[dict]:
    lines = (run / "trials/000/events.jsonl").read_text(encoding="utf-8").splitlines()
    return [json.loads(line) for line in lines]


def _when(run: Path, **match: str) -> float:
    """The first event with these fields (read here, not through the package)."""
    return next(e["t_s"] for e in _events(run) if all(e.get(k) == v for k, v in match.items()))


def _between(table: pd.DataFrame, column: str, lo: float, hi: float):
    inside = table[(table["t_s"] >= lo - 1e-9) & (table["t_s"] <= hi + 1e-9)]
    t, y = inside["t_s"].to_numpy(float), inside[column].to_numpy(float)
    keep = ~np.isnan(y)
    return t[keep], y[keep]


def _first_at(t: np.ndarray, z: np.ndarray, level: float) -> float:
    k = int(np.flatnonzero(z >= level)[0])
    return float(np.interp(level, z[k - 1 : k + 1], t[k - 1 : k + 1])) if k else float(t[0])


def _value(run: Path, name: str) -> float:
    return float(_summary(run)[name])


def test_the_run_completes_with_every_measure_but_the_missed_one(run: Path) -> None:
    row = _summary(run)
    assert row["status"] == "completed"
    values = {k: row[k] for k in row.index if k not in ("trial", "repeat", "status", "reason")}
    assert [k for k, v in values.items() if v == ""] == ["F1_retouch_t_s"]


def test_crossing_time_of_a_level(run: Path) -> None:
    samples = pd.read_csv(run / "trials/000/samples.csv")
    t, y = _between(samples, "F1_y_deg", 0, math.inf)
    k = int(np.flatnonzero(np.diff(np.sign(y - 20)) != 0)[0])  # y goes from below to above 20
    expected = t[k] + (20 - y[k]) * (t[k + 1] - t[k]) / (y[k + 1] - y[k])
    assert _value(run, "F1_reach_20deg_s") == pytest.approx(expected, abs=1e-9)
    assert 0 < expected < _when(run, event="contact", finger="F1")


def _step_window(run: Path) -> tuple[np.ndarray, np.ndarray]:
    """F1's bending from the mu step to F2's switch to force, as a fraction of its step."""
    samples = pd.read_csv(run / "trials/000/samples.csv")
    lo = _when(run, event="mu_set")
    hi = _when(run, event="mode", finger="F2", to="force")
    t, y = _between(samples, "F1_y_deg", lo, hi)
    assert t[0] == pytest.approx(lo) and t[-1] == pytest.approx(hi) and y[-1] > y[0] + 1
    return t, (y - y[0]) / (y[-1] - y[0])


def test_rise_time_settling_time_and_overshoot_of_the_mu_step(run: Path) -> None:
    t, z = _step_window(run)
    rise = _first_at(t, z, 0.9) - _first_at(t, z, 0.1)
    assert _value(run, "F1_rise_s") == pytest.approx(rise, abs=1e-9)
    k = int(np.flatnonzero(np.abs(z - 1) >= 0.05)[-1])  # the last sample outside the 5 % band
    edge = 1 + math.copysign(0.05, z[k] - 1)  # it leaves the band through this edge
    exit_t = t[k] + (edge - z[k]) * (t[k + 1] - t[k]) / (z[k + 1] - z[k])
    assert _value(run, "F1_settling_s") == pytest.approx(exit_t - t[0], abs=1e-9)
    assert _value(run, "F1_overshoot_pct") == pytest.approx(100 * (z.max() - 1), abs=1e-9)
    assert _value(run, "F1_overshoot_pct") > 0  # the force loop overshoots the new setpoint


def test_count_of_error_sign_changes_while_f1_holds_alone(run: Path) -> None:
    samples = pd.read_csv(run / "trials/000/samples.csv")
    lo, hi = _when(run, event="mu_set"), _when(run, event="contact", finger="F2")
    _, e = _between(samples, "F1_error_deg", lo, hi)
    side = np.sign(e)
    side = side[side != 0]
    assert _value(run, "F1_error_crossings") == np.count_nonzero(side[1:] != side[:-1]) > 0


def test_peak_time_and_a_tick_signal_at_the_forces_peak(run: Path) -> None:
    forces = pd.read_csv(run / "trials/000/forces.csv")
    samples = pd.read_csv(run / "trials/000/samples.csv")
    t_peak = float(forces["t_s"].to_numpy()[np.argmax(forces["Fy_N"].to_numpy())])
    assert _value(run, "Fy_peak_t_s") == pytest.approx(t_peak, abs=1e-9)
    # forces.csv is at 1 kHz, samples.csv at 10 Hz: F1's bending is interpolated at the peak
    y_at = np.interp(t_peak, samples["t_s"].to_numpy(float), samples["F1_y_deg"].to_numpy(float))
    assert _value(run, "F1_y_at_Fy_peak_deg") == pytest.approx(y_at, abs=1e-9)


def test_impulse_from_f1s_contact_to_the_release(run: Path) -> None:
    forces = pd.read_csv(run / "trials/000/forces.csv")
    lo = _when(run, event="contact", finger="F1")
    hi = _when(run, event="mode", to="idle")  # the release: the first finger to go idle
    t, f = _between(forces, "Fy_N", lo, hi)
    impulse = float(np.sum((f[1:] + f[:-1]) / 2 * np.diff(t)))
    assert _value(run, "Fy_impulse_Ns") == pytest.approx(impulse, rel=1e-12)
    assert abs(impulse) > 0


def test_an_event_that_never_happened_is_empty_warned_and_the_summarys_reason(run: Path) -> None:
    why = "the window bound 'F1 contact #2' never happened in this trial; the value is empty"
    assert _summary(run)["F1_retouch_t_s"] == ""
    assert _summary(run)["reason"] == f"measure F1_retouch_t_s: {why}"
    warnings = [e for e in _events(run) if e["event"] == "measure_warning"]
    assert warnings == [
        {
            "t_s": warnings[0]["t_s"],
            "event": "measure_warning",
            "measure": "F1_retouch_t_s",
            "reason": why,
        }
    ]


def test_the_report_recomputes_the_same_summary_reason_included(run: Path, tmp_path: Path) -> None:
    import shutil

    from softgrip_lab.report.rebuild import rebuild_reports

    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    before = (copy / "summary.csv").read_text(encoding="utf-8")
    (copy / "summary.csv").unlink()  # a finished run's lost table: every trial is recomputed
    rebuild_reports(copy)
    assert (copy / "summary.csv").read_text(encoding="utf-8") == before
