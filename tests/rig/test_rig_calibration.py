"""Calibration: identify the twin's fingers and thresholds, the calibration file round trip, and
the design check that guards validate and run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from softgrip_lab.cli import cli
from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.protocol.loader import load_protocol
from softgrip_lab.rig.rigfile import load_rig
from softgrip_lab.run.rehearsal import plan_protocol
from softgrip_lab.run.runner import run_protocol

ROOT = Path(__file__).resolve().parents[2]
SIM_RIG = ROOT / "protocols" / "rigs" / "sim.yaml"


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cal")
    run = run_protocol(ROOT / "protocols" / "calibration" / "identify.yaml", out=tmp / "id")
    return run, tmp


def test_identify_recovers_the_twins_plants_within_5_percent(identified, sglab) -> None:
    """Given each valve's own dead zone (the twin's is a little above the controller's 20 %
    bias, sim.fingers.F*.dead_zone_pct), identify recovers that finger's plant within 5 %."""
    run, tmp = identified
    sim = load_rig(SIM_RIG)[0].sim.fingers
    for f in ("F1", "F2"):
        p = sim[f]
        cal = tmp / f"calibration_{f}.yaml"
        dz = ["--dead-zone", str(p.dead_zone_pct)]
        result = sglab("identify", str(run.dir), "--out", str(cal), *dz, cwd=tmp)
        assert result.returncode == 0, result.stderr
        assert "A(z) = 1 z^2" in result.stderr and "fit" in result.stderr
        data = yaml.safe_load(cal.read_text())
        true = np.array([p.a1, p.a2, p.b1, p.b2])
        got = np.array(data["model"][f]["a"][1:] + data["model"][f]["b"])
        np.testing.assert_allclose(got, true, rtol=0.05)
        assert data["model"][f]["fit_pct"] > 90


def test_identification_as_a_protocol_measure(identified, sglab) -> None:
    """The identify protocol's ARX measures are the model sglab identify writes, and the twin's
    plant within 5 %; DC gain and pole magnitude match python-control on those coefficients."""
    run, tmp = identified
    cal = tmp / "measured.yaml"
    assert sglab("identify", str(run.dir), "--out", str(cal), cwd=tmp).returncode == 0
    data = yaml.safe_load(cal.read_text())
    row = run.summary.iloc[0]
    sim = load_rig(SIM_RIG)[0].sim.fingers
    for f in ("F1", "F2"):
        got = np.array([row[f"{f}_{c}"] for c in ("a1", "a2", "b1", "b2")], dtype=float)
        written = np.array(data["model"][f]["a"][1:] + data["model"][f]["b"])
        np.testing.assert_allclose(got, written, rtol=1e-4)  # calibration.yaml rounds
        p = sim[f]
        # with the 20 % bias as the dead zone (a valve's is 20.5 / 20.8 %) a1, b1, b2 stay
        # within 5 %; the small a2 takes the gap most (F1 +6.7 %), so it gets 10 %
        np.testing.assert_allclose(got[[0, 2, 3]], [p.a1, p.b1, p.b2], rtol=0.05)
        assert got[1] == pytest.approx(p.a2, rel=0.10)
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
        for o in ("a1", "a2", "b1", "b2", "dc_gain", "max_pole")
    )
    protocol = load_protocol_text(text).resolve()
    trial = run.dir / "trials" / "000"
    m = evaluate_measures(
        protocol.measures,
        read_csv_tolerant(trial / "samples.csv"),
        read_jsonl_tolerant(trial / "events.jsonl"),
        protocol.steps,
    )
    g = control.tf([m["b1"], m["b2"]], [1.0, m["a1"], m["a2"]], 0.1)
    assert m["dc_gain"] == pytest.approx(float(control.dcgain(g)), rel=1e-9)
    assert m["max_pole"] == pytest.approx(float(np.max(np.abs(control.poles(g)))), rel=1e-9)


def test_thresholds_and_the_calibration_file_round_trip(identified, sglab, tmp_path) -> None:
    run, _tmp = identified
    tri = run_protocol(ROOT / "protocols" / "calibration" / "thresholds.yaml", out=tmp_path / "tri")
    cal = tmp_path / "calibration.yaml"
    assert sglab("identify", str(run.dir), "--out", str(cal), cwd=tmp_path).returncode == 0
    assert sglab("identify", str(tri.dir), "--out", str(cal), cwd=tmp_path).returncode == 0
    data = yaml.safe_load(cal.read_text())
    assert set(data["model"]) == set(data["fingers"]) == {"F1", "F2"}  # both runs merged
    for f in ("F1", "F2"):  # the measure and the calibration compute the same percentile
        assert data["fingers"][f]["e_tr_deg"] == pytest.approx(
            tri.summary[f"{f}_error_p80_deg"][0], rel=0.05
        )
    rig = tmp_path / "rig.yaml"
    rig.write_text(SIM_RIG.read_text() + "calibration: calibration.yaml\n")
    loaded = load_rig(rig)[0]
    assert loaded.model["F1"].a == data["model"]["F1"]["a"]
    for f in ("F1", "F2"):  # identify states the dead zone and the Ts the data were taken at
        assert data["model"][f]["Ts_s"] == 0.1 and data["model"][f]["dead_zone_pct"] == 20.0
        assert loaded.plant_model(f).source == str(run.dir)  # the checks use it
    assert loaded.fingers["F2"].e_tr_deg == data["fingers"]["F2"]["e_tr_deg"]
    used = run_protocol(ROOT / "protocols" / "light_touch.yaml", rig=rig, out=tmp_path / "lt")
    assert (used.manifest.fingers or {})["F2"].e_tr_deg == data["fingers"]["F2"]["e_tr_deg"]


UNSTABLE = """name: greedy
controller:
  K_f: 2.5
steps:
  - kind: wait
    duration_s: 1
"""


def test_unstable_gains_are_refused_where_the_protocol_sets_them(tmp_path, sglab) -> None:
    path = tmp_path / "greedy.yaml"
    path.write_text(UNSTABLE)
    result = sglab("validate", str(path), cwd=tmp_path)
    assert result.returncode == 2
    assert (
        f"{path}:3:8: F1 force loop (D_f, K_f = 2.5): unstable, largest pole magnitude 1.09; "
        "stable for 0 < K_f < 1.92"
    ) in result.stdout
    ran = sglab("run", str(path), "--out", str(tmp_path / "run"), cwd=tmp_path)
    assert ran.returncode == 2 and "unstable" in ran.stderr
    assert not (tmp_path / "run").exists()


def test_marginal_gains_warn(tmp_path) -> None:
    path = tmp_path / "edgy.yaml"
    path.write_text(UNSTABLE.replace("2.5", "1.85"))
    run = run_protocol(path, out=tmp_path / "run")
    assert any("F1 force loop" in w and "marginal" in w for w in run.manifest.warnings)


@pytest.mark.slow
def test_design_command_prints_the_papers_numbers(sglab, tmp_path) -> None:
    result = sglab("design", "--rig", str(SIM_RIG), "--out", str(tmp_path / "d"), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "open-loop poles: 0.7148, 0.0507; zeros: -8.8390; DC gain 1.4805" in result.stdout
    assert "0.9497" in result.stdout and "0.8296+0.1524j" in result.stdout
    assert "F1 stable for 0 < K_t < 0.3382 and 0 < K_f < 1.919" in result.stdout
    assert (tmp_path / "d" / "F1_root_locus_force.png").stat().st_size > 5000
    bad = tmp_path / "bad.yaml"
    bad.write_text("controller: {K_t: 0.5}\n")
    assert (
        sglab("design", "--rig", str(bad), "--out", str(tmp_path / "e"), cwd=tmp_path).returncode
        == 1
    )


def test_run_protocol_raises_for_unstable_gains(tmp_path) -> None:
    path = tmp_path / "greedy.yaml"
    path.write_text(UNSTABLE)
    with pytest.raises(ValidationFailed, match="unstable"):
        run_protocol(path, out=tmp_path / "x")


# -- each finger's own model ----------------------------------------------------------------

KT_031 = UNSTABLE.replace("K_f: 2.5", "K_t: 0.31")
F2_UNSTABLE = "F2 tracking loop (D_t, K_t = 0.31): unstable, largest pole magnitude 1.004"
F2_RANGE = "stable for 0 < K_t < 0.290"


def test_k_t_031_on_the_sim_rig_is_refused_by_validate_run_and_plan(tmp_path) -> None:
    """The twin's F2 (slow pole 0.85) goes unstable above K_t ~ 0.29; F1 holds to 0.338."""
    path = tmp_path / "kt.yaml"
    path.write_text(KT_031)
    result = CliRunner().invoke(cli, ["validate", str(path), "--rig", str(SIM_RIG)])
    assert result.exit_code == 2
    assert f"{path}:3:8: {F2_UNSTABLE}; {F2_RANGE}" in result.output
    assert "warning: F1 tracking loop (D_t, K_t = 0.31): marginal" in result.output
    assert "F1 tracking loop (D_t, K_t = 0.31): unstable" not in result.output
    with pytest.raises(ValidationFailed, match=f"F2 tracking loop.*unstable.*{F2_RANGE}"):
        run_protocol(path, rig=SIM_RIG, out=tmp_path / "run")
    assert not (tmp_path / "run").exists()
    with pytest.raises(ValidationFailed, match=f"F2 tracking loop.*unstable.*{F2_RANGE}"):
        plan_protocol(load_protocol(path), load_rig(SIM_RIG)[0], rig_path=str(SIM_RIG))
    planned = CliRunner().invoke(cli, ["plan", str(path), "--rig", str(SIM_RIG)])
    assert planned.exit_code == 2 and f"{path}:3:8: {F2_UNSTABLE}" in planned.output


def _rig_with(tmp_path: Path, name: str, extra: str) -> Path:
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(SIM_RIG.read_text() + extra)
    return path


@pytest.mark.slow
def test_design_prints_f2s_own_poles_and_exits_1_when_it_is_unstable(tmp_path) -> None:
    rig = _rig_with(tmp_path, "kt.yaml", "controller: {K_t: 0.31}\n")
    result = CliRunner().invoke(cli, ["design", "--rig", str(rig), "--out", str(tmp_path / "d")])
    assert result.exit_code == 1
    out = result.output
    f1, f2 = out.index("F1 plant:"), out.index("F2 plant:")
    assert "open-loop poles: 0.7148, 0.0507; zeros: -8.8390" in out[f1:f2]
    own = "F2 plant: the twin's own plant (sim.fingers.F2) at Ts_s = 0.1 s, dead zone 20.8 %"
    assert own in out
    assert "open-loop poles: 0.8500, 0.0507; zeros: -8.8390; DC gain 1.4805" in out[f2:]
    assert F2_UNSTABLE in out and "F2 stable for 0 < K_t < 0.2898 and 0 < K_f < 2.601" in out
    # F2's closed-loop poles are the roots of its own characteristic polynomial, written out here
    p = load_rig(SIM_RIG)[0].sim.fingers["F2"]
    char = np.polyadd(
        np.polymul([1.0, -2.0, 1.0], [1.0, p.a1, p.a2]),
        0.31 * np.polymul([1.0, -0.97], [p.b1, p.b2]),
    )
    line = out[f2:].split("closed-loop poles: ")[1].splitlines()[0]
    printed = np.sort_complex(np.array([complex(v) for v in line.split(", ")]))
    np.testing.assert_allclose(printed, np.sort_complex(np.roots(char)), atol=1e-4)


@pytest.mark.slow
def test_design_figures_name_the_finger_and_rig_per_rig_file(tmp_path, monkeypatch) -> None:
    """Two rig files with the same name: get their own folders; every title names the finger."""
    from matplotlib.figure import Figure

    titles: list[str] = []
    save = Figure.savefig

    def recording(fig, path, **kw):
        titles.append(fig.get_suptitle() or fig.axes[0].get_title())
        return save(fig, path, **kw)

    monkeypatch.setattr(Figure, "savefig", recording)
    monkeypatch.chdir(tmp_path)
    folders = []
    for sub in ("a", "b"):
        rig = _rig_with(tmp_path, f"{sub}/lab.yaml", "")
        result = CliRunner().invoke(cli, ["design", "--rig", str(rig)])
        assert result.exit_code == 0, result.output
        folders.append(Path(result.output.splitlines()[-1]))
    assert folders[0] != folders[1] and all(f.parts[:2] == ("reports", "design") for f in folders)
    for folder in folders:
        assert {p.name for p in folder.iterdir()} >= {"F1_root_locus_force.png", "F2_responses.pdf"}
    assert sum(t.startswith("F2, rig sim (") for t in titles) == 8  # 2 figures x 2 formats x 2
    assert any(t.startswith("F1, rig sim (") and "root locus" in t for t in titles)


MODEL_AT = """model:
  F1:
    a: [1.0, -0.7655, 0.03624]
    b: [0.04074, 0.3601]
    dead_zone_pct: 20
    Ts_s: {ts}
  F2:
    a: [1.0, -0.7655, 0.03624]
    b: [0.04074, 0.3601]
    dead_zone_pct: 20
    Ts_s: 0.1
"""


def test_a_model_identified_at_another_ts_is_refused_where_it_is_stated(tmp_path) -> None:
    rig = _rig_with(tmp_path, "rig.yaml", MODEL_AT.format(ts=0.01))
    with pytest.raises(ValidationFailed) as exc:
        load_rig(rig)
    line = SIM_RIG.read_text().count("\n") + 6
    assert str(exc.value).startswith(f"{rig}:{line}:")
    assert (
        "F1's model (model.F1) was identified at Ts_s = 0.01 s but the rig runs at "
        "Ts_s = 0.1 s" in str(exc.value)
    )
    result = CliRunner().invoke(
        cli, ["validate", str(ROOT / "protocols" / "light_touch.yaml"), "--rig", str(rig)]
    )
    assert result.exit_code == 2 and f"{rig}:{line}:" in result.output
    assert load_rig(_rig_with(tmp_path, "ok.yaml", MODEL_AT.format(ts=0.1)))[0].plant_model("F1")


def test_validate_prints_a_bad_rigs_problems_once_and_counts_the_protocols_alone(tmp_path) -> None:
    rig = _rig_with(tmp_path, "rig.yaml", MODEL_AT.format(ts=0.01))
    protocols = [
        str(ROOT / "protocols" / name) for name in ("light_touch.yaml", "tracking_validation.yaml")
    ]
    result = CliRunner().invoke(cli, ["validate", *protocols, "--rig", str(rig)])
    assert result.exit_code == 2
    assert result.output.count("was identified at Ts_s = 0.01 s") == 1, result.output
    assert "2 of 2 protocols valid" in result.output


def test_a_calibration_at_another_ts_is_refused_in_the_calibration_file(tmp_path) -> None:
    (tmp_path / "calibration.yaml").write_text("# identified at 10 ms\n" + MODEL_AT.format(ts=0.01))
    rig = _rig_with(tmp_path, "rig.yaml", "calibration: calibration.yaml\n")
    with pytest.raises(ValidationFailed) as exc:
        load_rig(rig)
    assert str(exc.value).startswith(f"{tmp_path / 'calibration.yaml'}:7:")


def test_a_hardware_rig_at_another_ts_needs_its_own_model(tmp_path) -> None:
    """Without a model a hardware rig gets the paper's, labelled 0.1 s: at 0.05 s it is refused
    at Ts_s; the example rig states each finger's model, refused there."""
    bare = tmp_path / "bare.yaml"
    bare.write_text("name: bare\nTs_s: 0.05\ndevices:\n  bending: {driver: camera}\n")
    with pytest.raises(ValidationFailed) as exc:
        load_rig(bare)
    assert [(p.path, p.line, p.col) for p in exc.value.problems] == [(str(bare), 2, 7)] * 2
    assert "the paper's model (eq. 2)) was identified at Ts_s = 0.1 s" in str(exc.value)
    example = (ROOT / "protocols" / "rigs" / "lab.example.yaml").read_text()
    rig = tmp_path / "lab.yaml"
    rig.write_text(example.replace("Ts_s: 0.1 ", "Ts_s: 0.05", 1))
    with pytest.raises(ValidationFailed) as exc:
        load_rig(rig)
    lines = [
        i + 1 for i, ln in enumerate(example.splitlines()) if ln.strip().startswith("Ts_s: 0.1")
    ]
    assert [p.line for p in exc.value.problems] == lines[1:]  # model.F1.Ts_s, model.F2.Ts_s
    lab = load_rig(ROOT / "protocols" / "rigs" / "lab.example.yaml")[0]
    for f in ("F1", "F2"):  # the example states each finger's model
        m = lab.plant_model(f)
        assert (m.a, m.b, m.dead_zone_pct, m.Ts_s) == (
            [1.0, -0.7655, 0.03624],
            [0.04074, 0.3601],
            20.0,
            0.1,
        )


def test_on_a_hardware_rig_the_checks_do_not_use_the_twins_plant() -> None:
    hw = load_rig(ROOT / "protocols" / "rigs" / "lab.example.yaml")[0]
    sim = load_rig(SIM_RIG)[0]
    assert hw.plant_model("F2").a == [1.0, -0.7655, 0.03624]  # stated in the file
    assert sim.plant_model("F2").a == [1.0, sim.sim.fingers["F2"].a1, sim.sim.fingers["F2"].a2]
