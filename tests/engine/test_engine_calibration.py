"""Calibration: identify the twin's fingers and thresholds, the calibration file round trip, and
the design check that guards validate and run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from softgrip_lab.engine.rigfile import load_rig
from softgrip_lab.engine.runner import run_protocol
from softgrip_lab.errors import ValidationFailed

ROOT = Path(__file__).resolve().parents[2]
SIM_RIG = ROOT / "protocols" / "rigs" / "sim.yaml"


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cal")
    run = run_protocol(ROOT / "protocols" / "calibration" / "identify.yaml", out=tmp / "id")
    return run, tmp


def test_identify_recovers_the_twins_plants_within_5_percent(identified, run_sglab) -> None:
    run, tmp = identified
    cal = tmp / "calibration.yaml"
    result = run_sglab("identify", str(run.dir), "--out", str(cal), cwd=tmp)
    assert result.returncode == 0, result.stderr
    assert "A(z) = 1 z^2" in result.stderr and "fit" in result.stderr
    data = yaml.safe_load(cal.read_text())
    sim = load_rig(SIM_RIG)[0].sim.fingers
    for f in ("F1", "F2"):
        p = sim[f]
        true = np.array([p.a1, p.a2, p.b1, p.b2])
        got = np.array(data["model"][f]["a"][1:] + data["model"][f]["b"])
        np.testing.assert_allclose(got, true, rtol=0.05)
        assert data["model"][f]["fit_pct"] > 90


def test_identification_as_a_protocol_measure(identified, run_sglab) -> None:
    """The identify protocol's ARX measures are the model sglab identify writes, and the twin's
    plant within 5 %; DC gain and pole magnitude match python-control on those coefficients."""
    run, tmp = identified
    cal = tmp / "measured.yaml"
    assert run_sglab("identify", str(run.dir), "--out", str(cal), cwd=tmp).returncode == 0
    data = yaml.safe_load(cal.read_text())
    row = run.summary.iloc[0]
    sim = load_rig(SIM_RIG)[0].sim.fingers
    for f in ("F1", "F2"):
        got = np.array([row[f"{f}_{c}"] for c in ("a1", "a2", "b1", "b2")], dtype=float)
        written = np.array(data["model"][f]["a"][1:] + data["model"][f]["b"])
        np.testing.assert_allclose(got, written, rtol=1e-4)  # calibration.yaml rounds
        p = sim[f]
        np.testing.assert_allclose(got, [p.a1, p.a2, p.b1, p.b2], rtol=0.05)
        assert row[f"{f}_fit_pct"] == pytest.approx(data["model"][f]["fit_pct"], abs=0.05)


def test_arx_measure_outputs_against_python_control(identified) -> None:
    import control

    from softgrip_lab.data.measures import evaluate_measures
    from softgrip_lab.data.reader import read_csv_tolerant, read_jsonl_tolerant
    from softgrip_lab.protocol.loader import load_protocol_text

    run, _ = identified
    window = "from: {step: prbs_f1}, to: {step: prbs_f1, edge: end}"
    text = (ROOT / "protocols" / "calibration" / "identify.yaml").read_text().split("measures:")[0]
    text += "measures:\n" + "".join(
        f"  {o}: {{identify: arx, finger: F1, output: {o}, {window}}}\n"
        for o in ("a1", "a2", "b1", "b2", "dc_gain", "max_pole"))
    protocol = load_protocol_text(text).resolve()
    trial = run.dir / "trials" / "000"
    m = evaluate_measures(protocol.measures, read_csv_tolerant(trial / "samples.csv"),
                          read_jsonl_tolerant(trial / "events.jsonl"), protocol.steps)
    g = control.tf([m["b1"], m["b2"]], [1.0, m["a1"], m["a2"]], 0.1)
    assert m["dc_gain"] == pytest.approx(float(control.dcgain(g)), rel=1e-9)
    assert m["max_pole"] == pytest.approx(float(np.max(np.abs(control.poles(g)))), rel=1e-9)


def test_thresholds_and_the_calibration_file_round_trip(identified, run_sglab, tmp_path) -> None:
    run, _tmp = identified
    tri = run_protocol(ROOT / "protocols" / "calibration" / "thresholds.yaml", out=tmp_path / "tri")
    cal = tmp_path / "calibration.yaml"
    assert run_sglab("identify", str(run.dir), "--out", str(cal), cwd=tmp_path).returncode == 0
    assert run_sglab("identify", str(tri.dir), "--out", str(cal), cwd=tmp_path).returncode == 0
    data = yaml.safe_load(cal.read_text())
    assert set(data["model"]) == set(data["fingers"]) == {"F1", "F2"}  # both runs merged
    for f in ("F1", "F2"):  # the measure and the calibration compute the same percentile
        assert data["fingers"][f]["e_tr_deg"] == pytest.approx(tri.summary[f"{f}_error_p80_deg"][0],
                                                               rel=0.05)
    rig = tmp_path / "rig.yaml"
    rig.write_text(SIM_RIG.read_text() + "calibration: calibration.yaml\n")
    loaded = load_rig(rig)[0]
    assert loaded.model["F1"].a == data["model"]["F1"]["a"]
    assert loaded.fingers["F2"].e_tr_deg == data["fingers"]["F2"]["e_tr_deg"]
    used = run_protocol(ROOT / "protocols" / "light_touch.yaml", rig=rig, out=tmp_path / "lt")
    assert used.manifest["fingers"]["F2"]["e_tr_deg"] == data["fingers"]["F2"]["e_tr_deg"]


UNSTABLE = """name: greedy
controller:
  K_f: 2.5
steps:
  - kind: wait
    duration_s: 1
"""


def test_unstable_gains_are_refused_where_the_protocol_sets_them(tmp_path, run_sglab) -> None:
    path = tmp_path / "greedy.yaml"
    path.write_text(UNSTABLE)
    result = run_sglab("validate", str(path), cwd=tmp_path)
    assert result.returncode == 2
    assert (f"{path}:3:8: F1 force loop (D_f, K_f = 2.5): unstable, largest pole magnitude 1.09; "
            "stable for 0 < K_f < 1.92") in result.stdout
    ran = run_sglab("run", str(path), "--out", str(tmp_path / "run"), cwd=tmp_path)
    assert ran.returncode == 2 and "unstable" in ran.stderr
    assert not (tmp_path / "run").exists()


def test_marginal_gains_warn(tmp_path) -> None:
    path = tmp_path / "edgy.yaml"
    path.write_text(UNSTABLE.replace("2.5", "1.85"))
    run = run_protocol(path, out=tmp_path / "run")
    assert any("F1 force loop" in w and "marginal" in w for w in run.manifest["warnings"])


def test_design_command_prints_the_papers_numbers(run_sglab, tmp_path) -> None:
    result = run_sglab("design", "--rig", str(SIM_RIG), "--out", str(tmp_path / "d"), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "open-loop poles: 0.7148, 0.0507; zeros: -8.8390; DC gain 1.4805" in result.stdout
    assert "0.9497" in result.stdout and "0.8296+0.1524j" in result.stdout
    assert "F1 stable for 0 < K_t < 0.3382 and 0 < K_f < 1.919" in result.stdout
    assert (tmp_path / "d" / "F1_root_locus_force.png").stat().st_size > 5000
    bad = tmp_path / "bad.yaml"
    bad.write_text("controller: {K_t: 0.5}\n")
    assert run_sglab("design", "--rig", str(bad), "--out", str(tmp_path / "e"), cwd=tmp_path).returncode == 1


def test_run_protocol_raises_for_unstable_gains(tmp_path) -> None:
    path = tmp_path / "greedy.yaml"
    path.write_text(UNSTABLE)
    with pytest.raises(ValidationFailed, match="unstable"):
        run_protocol(path, out=tmp_path / "x")
