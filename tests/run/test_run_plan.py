"""`sglab plan`: rehearsals on the twin predict timelines, durations and failures."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from softgrip_lab.cli import cli
from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.protocol.loader import load_protocol, load_protocol_text
from softgrip_lab.rig.rigfile import RigDevices, load_rig, load_rig_text
from softgrip_lab.run.rehearsal import plan_protocol, rehearsed_samples, twin_of
from softgrip_lab.run.runner import run_protocol

ROOT = Path(__file__).resolve().parents[2]
LIGHT_TOUCH = (ROOT / "protocols" / "light_touch.yaml").read_text()
SIM_RIG = ROOT / "protocols" / "rigs" / "sim.yaml"
ROBUSTNESS = ROOT / "protocols" / "pullout_robustness.yaml"


def _plan(text: str, rig=None):
    rig = rig or load_rig(ROOT / "protocols" / "rigs" / "sim.yaml")[0]
    return plan_protocol(load_protocol_text(text), rig)


def _contacts(text: str) -> dict[str, float]:
    plan = _plan(text)
    assert plan.points[0].status == "completed"
    return dict(plan.points[0].contacts)


def test_light_touch_timeline() -> None:
    plan = _plan(LIGHT_TOUCH)
    p = plan.points[0]
    contacts = dict(p.contacts)
    assert p.status == "completed" and plan.failures == []
    assert 0 < contacts["F1"] < contacts["F2"]
    assert [s.label for s in p.steps][:3] == ["prompt", "ramp", "wait_for_contact"]
    wait = p.steps[3]
    assert wait.start_s == pytest.approx(
        contacts["F1"]
    ) and wait.end_s - wait.start_s == pytest.approx(10)
    assert plan.total_s == pytest.approx(p.duration_s) and plan.prompts_per_trial == 1


def test_a_smaller_cylinder_is_touched_later() -> None:
    small = LIGHT_TOUCH.replace("radius_mm: 20", "radius_mm: 15")
    assert _contacts(small)["F1"] > _contacts(LIGHT_TOUCH)["F1"]


def test_a_cylinder_10_mm_towards_f2_is_touched_later_by_f1_and_sooner_by_f2() -> None:
    shifted = LIGHT_TOUCH.replace("x_mm: 0", "x_mm: -10")
    base, moved = _contacts(LIGHT_TOUCH), _contacts(shifted)
    # F2 ramps 10 s after F1's contact, so compare F2's time from its own ramp start
    assert moved["F1"] > base["F1"]
    assert moved["F2"] - moved["F1"] < base["F2"] - base["F1"]


def test_the_sweep_duration_counts_every_repeat() -> None:
    plan = plan_protocol(
        load_protocol(ROOT / "protocols" / "pullout_sweep.yaml"),
        load_rig(ROOT / "protocols" / "rigs" / "sim.yaml")[0],
    )
    assert len(plan.points) == 6 and plan.n_trials == 30
    assert plan.total_s == pytest.approx(5 * sum(p.duration_s for p in plan.points))


def test_a_rig_with_a_faster_tick_gives_its_own_timeline() -> None:
    fast = load_rig_text("Ts_s: 0.05\n", "fast.yaml")
    starts = [s.start_s for s in _plan(LIGHT_TOUCH, fast).points[0].steps]
    assert any(round(t / 0.05) % 2 for t in starts)  # some step starts between 0.1 s ticks


def test_a_hardware_rig_is_rehearsed_on_simulated_devices() -> None:
    hw = load_rig_text("clock: realtime\ndevices:\n  valves: {driver: board}\n", "lab.yaml")
    twin = twin_of(hw)
    assert twin.clock == "simulated" and twin.devices == RigDevices()
    assert twin.Ts_s == hw.Ts_s and twin.fingers == hw.fingers


def test_plan_cli_predicts_a_failure_and_exits_1(tmp_path: Path, sglab) -> None:
    path = tmp_path / "hurry.yaml"
    path.write_text(LIGHT_TOUCH.replace("timeout_s: 60", "timeout_s: 3", 1))
    result = sglab("plan", str(path), cwd=tmp_path)
    assert result.returncode == 1, result.stderr
    assert (
        "predicted failure: wait_for_contact: no contact on F1 within timeout_s = 3 s"
        in result.stdout
    )
    assert "the twin predicts 1 of 1 rehearsed trials fail" in result.stdout
    assert not list(tmp_path.glob("reports"))  # a rehearsal writes no run directory


# -- the same gates as run ------------------------------------------------------------------


def test_plan_refuses_an_unstable_rig_as_validate_and_run_do(tmp_path: Path) -> None:
    """K_f = 3 is unstable on both fingers: plan exits 2 with the same located problems."""
    rig = tmp_path / "greedy.yaml"
    rig.write_text(
        SIM_RIG.read_text().replace(
            "  F2: {e_tr_deg: 4.71}\n", "  F2: {e_tr_deg: 4.71}\ncontroller: {K_f: 3}\n", 1
        )
    )
    proto = tmp_path / "light_touch.yaml"
    proto.write_text(LIGHT_TOUCH)
    runner = CliRunner()
    planned = runner.invoke(cli, ["plan", str(proto), "--rig", str(rig)])
    validated = runner.invoke(cli, ["validate", str(proto), "--rig", str(rig)])
    assert planned.exit_code == 2 and validated.exit_code == 2
    at = rig.read_text().splitlines().index("controller: {K_f: 3}") + 1
    for f, limit in (("F1", "1.92"), ("F2", "2.60")):
        line = f"{rig}:{at}:19: {f} force loop (D_f, K_f = 3): unstable, largest pole magnitude"
        assert line in planned.output and line in validated.output
        assert f"stable for 0 < K_f < {limit}" in planned.output
    with pytest.raises(ValidationFailed):
        run_protocol(proto, rig=rig, out=tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_plan_warns_of_marginal_gains_as_run_does() -> None:
    plan = _plan(LIGHT_TOUCH.replace("name: light_touch", "name: edgy\ncontroller: {K_f: 1.85}"))
    assert any(w.startswith("warning: F1 force loop") and "marginal" in w for w in plan.warnings)


# -- vary: every trial counted and timed, the rehearsed draws named -----------------------


def test_plan_counts_and_times_every_vary_draw() -> None:
    """The robustness study: 6 points x 200 draws = 1,200 trials of ~46 s, about 15 h."""
    loaded = load_protocol(ROBUSTNESS)
    plan = plan_protocol(loaded, load_rig(SIM_RIG)[0])
    assert plan.n_trials == loaded.n_trials == 1200
    assert [p.trial for p in plan.points] == [0, 200, 400, 600, 800, 1000]
    assert plan.draws == [0] and all(p.sample == 0 and p.varied for p in plan.points)
    assert plan.total_s == pytest.approx(200 * sum(p.duration_s for p in plan.points))
    assert 14 * 3600 < plan.total_s < 17 * 3600


def test_plan_cli_says_which_draws_it_rehearsed(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        cli, ["plan", str(ROBUSTNESS), "--set", "samples=5", "--set", "mu=2", "--draws", "2"]
    )
    assert result.exit_code == 0, result.output
    assert "5 trial(s) (1 points x 5 draws x 1 repeats)" in result.output
    assert "rehearsed vary: draw(s) 0, 4 of 5" in result.output
    assert "draw 4 of 5), trial 4" in result.output
    assert "drawn: sim.finger_object_mu_kinetic = " in result.output


def test_rehearsed_draws_are_spread_over_the_samples() -> None:
    assert rehearsed_samples(1, 1) == [0] and rehearsed_samples(200, 1) == [0]
    assert rehearsed_samples(200, 3) == [0, 100, 199]
    assert rehearsed_samples(3, 10) == [0, 1, 2]


def test_a_rehearsed_draw_is_the_runs_trial(tmp_path: Path) -> None:
    """Same draws, same seed: the twin's measure in the plan is the run's, trial for trial."""
    overrides = {"samples": 2, "mu": 2}
    loaded = load_protocol(ROBUSTNESS, overrides)
    plan = plan_protocol(loaded, load_rig(SIM_RIG)[0], seed=7, draws=2)
    run = run_protocol(ROBUSTNESS, rig=SIM_RIG, out=tmp_path / "run", overrides=overrides, seed=7)
    assert [p.trial for p in plan.points] == list(run.summary["trial"]) == [0, 1]
    for p, peak in zip(plan.points, run.summary["peak_pullout_N"], strict=True):
        assert p.measures["peak_pullout_N"] == pytest.approx(float(peak), rel=1e-6)
    assert plan.points[0].varied != plan.points[1].varied


# -- every contact on the timeline ----------------------------------------------------------

TWO_GRASPS = LIGHT_TOUCH.replace(
    """  - kind: release
    finger: both
""",
    """  - kind: release
    finger: both
  - kind: wait
    id: open
    duration_s: 8
  - kind: ramp
    finger: F1
    slope_deg_s: 4
  - kind: wait_for_contact
    id: again
    finger: F1
    timeout_s: 60
  - kind: release
    finger: both
""",
)


def test_plan_marks_every_contact_of_a_finger(tmp_path: Path) -> None:
    plan = _plan(TWO_GRASPS)
    p = plan.points[0]
    assert p.status == "completed", p.reason
    first, second = p.contact_times("F1")
    assert first < p.contact_times("F2")[0] < second
    proto = tmp_path / "two.yaml"
    proto.write_text(TWO_GRASPS)
    result = CliRunner().invoke(cli, ["plan", str(proto)])
    rows = [ln for ln in result.output.splitlines() if "F1 contact at" in ln]
    assert len(rows) == 2
    assert f"F1 contact at {first:.1f} s" in rows[0] and "wait_for_contact" in rows[0]
    assert f"F1 contact at {second:.1f} s" in rows[1] and "wait_for_contact (again)" in rows[1]
