"""``sglab twin fit`` in-process (CliRunner): the round trip (runs made on a twin with F1's
stiffness +20 % and the wrap friction -15 %, fitted from the shipped twin, give those values
back within 5 %), the files it writes, and its refusals (exit 2, named)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from softgrip_lab.cli import cli
from softgrip_lab.rig.rigfile import load_rig
from softgrip_lab.testing.fit_runs import K_F1, MU_K, SIM_RIG, Recorded, record_fit_runs


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Recorded:
    """The two small runs recorded on the perturbed twin."""
    return record_fit_runs(tmp_path_factory.mktemp("fit_runs"))


def twin_fit(*args: str | Path) -> Result:
    """``sglab twin fit ARGS...`` in this process."""
    return CliRunner().invoke(cli, ["twin", "fit", *map(str, args)])


def test_the_fit_recovers_the_perturbed_twin_within_5_percent(
    recorded: Recorded, tmp_path: Path
) -> None:
    out = tmp_path / "fitted.yaml"
    params = f"{K_F1},{MU_K}"
    result = twin_fit(
        recorded.single,
        recorded.pull,
        "--params",
        params,
        "--rig",
        SIM_RIG,
        "--out",
        out,
        "--workers",
        "2",
    )
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == str(out)
    fitted, _ = load_rig(out)  # the rig loader reads it back: a valid rig file
    default, _ = load_rig(SIM_RIG)
    got = {
        K_F1: fitted.sim.fingers["F1"].bending_stiffness_Nmm_per_deg,
        MU_K: fitted.sim.finger_object_mu_kinetic,
    }
    for name, value in got.items():
        assert value == pytest.approx(recorded.truth[name], rel=0.05), name
    # nothing else of the twin moved
    assert fitted.sim.fingers["F2"] == default.sim.fingers["F2"]
    assert (
        fitted.sim.model_copy(
            update={
                "fingers": default.sim.fingers,
                "finger_object_mu_kinetic": default.sim.finger_object_mu_kinetic,
            }
        )
        == default.sim
    )
    table = (tmp_path / "fitted.fit.md").read_text(encoding="utf-8")
    k_row = next(line for line in table.splitlines() if line.startswith(f"| {K_F1} "))
    assert "| 0.88 |" in k_row and "+20.0%" in k_row
    assert f"| {recorded.single} | contact_force_N | 4 |" in table
    assert f"| {recorded.pull} | peak_pullout_N | 2 |" in table
    assert f"{K_F1}: 0.88 -> " in result.stderr


def test_too_little_data_names_the_parameter_it_cannot_determine(
    recorded: Recorded, tmp_path: Path
) -> None:
    out = tmp_path / "fitted.yaml"
    result = twin_fit(recorded.single, "--params", f"{K_F1},{MU_K}", "--rig", SIM_RIG, "--out", out)
    assert result.exit_code == 2
    assert f"sglab: twin fit {recorded.single}: these runs cannot determine" in result.stderr
    assert f"{MU_K}: no recorded measure changes with it" in result.stderr
    assert not out.exists() and result.stdout == ""
    assert list(tmp_path.iterdir()) == []  # its scratch trials are gone too


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--params", "sim.fingers.F1.contact_stiffness"], "'contact_stiffness' is not a numeric"),
        (["--params", "sim.plate_friction", "--workers", "0"], "Invalid value for '--workers'"),
        (["--params", "sim.plate_friction", "--scheduler", "tcp://x:1"], "--scheduler is for"),
        (["--params", "sim.plate_friction", "--out", "no/such/dir/f.yaml"], "no folder no/such"),
    ],
)
def test_bad_options_exit_2_and_say_which(
    recorded: Recorded, args: list[str], words: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    result = twin_fit(recorded.single, "--rig", SIM_RIG, *args)
    assert result.exit_code == 2
    assert words in result.stderr


def test_a_folder_that_is_not_a_run_is_refused_by_name(tmp_path: Path) -> None:
    result = twin_fit(tmp_path, "--params", K_F1)
    assert result.exit_code == 2
    assert f"not a run directory: no manifest.json in {tmp_path}" in result.stderr


def test_a_run_without_its_protocol_is_refused_by_name(recorded: Recorded, tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "manifest.json").write_text(
        json.dumps(json.loads((recorded.single / "manifest.json").read_text())), encoding="utf-8"
    )
    result = twin_fit(run, "--params", K_F1)
    assert result.exit_code == 2
    assert f"{run}: no protocol.yaml" in result.stderr


def test_without_rig_the_fit_starts_from_the_rig_the_run_recorded(recorded: Recorded) -> None:
    """The single-finger run was made on the perturbed rig: fitted from it, nothing moves."""
    result = twin_fit(recorded.single, "--params", K_F1)
    assert result.exit_code == 0, result.output
    out = recorded.single / "fitted.yaml"
    assert result.stdout.strip() == str(out)
    text = out.read_text(encoding="utf-8")
    assert text.startswith(f"# softgrip-lab rig, written by `sglab twin fit` from {recorded.rig}")
    fitted, _ = load_rig(out)
    k = fitted.sim.fingers["F1"].bending_stiffness_Nmm_per_deg
    assert k == pytest.approx(recorded.truth[K_F1], rel=1e-9)
    assert (recorded.single / "fitted.fit.md").is_file()
