"""What each step kind does to the fingers, the arm and the trial, seen in the written data."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from softgrip_lab.testing.protocols import grasp_protocol


def grasp_f1(name: str, then: list[str], measures: tuple[str, ...] = ()) -> str:
    """F1 ramps at 4 deg/s onto the pinch cylinder on the load cell, holds with mu = 2, then
    ``then``."""
    return grasp_protocol(name, slope_deg_s=4, timeout_s=30, then=then, measures=measures)


def _trial(run, i: int = 0) -> tuple[pd.DataFrame, list[dict]]:
    d = run.dir / "trials" / f"{i:03d}"
    events = [json.loads(line) for line in (d / "events.jsonl").read_text().splitlines()]
    return pd.read_csv(d / "samples.csv"), events


def _event(events: list[dict], name: str, /, **match) -> dict:
    return next(
        e for e in events if e["event"] == name and all(e.get(k) == v for k, v in match.items())
    )


def test_a_held_finger_stays_in_force_mode_through_later_steps(run_text, exact_rig) -> None:
    text = grasp_f1(
        "held",
        [
            "{kind: wait, duration_s: 3}",
            "{kind: ramp, finger: F2, slope_deg_s: 4}",
            "{kind: wait_for_contact, finger: F2, timeout_s: 30}",
            "{kind: wait, duration_s: 3}",
        ],
    )
    s, ev = _trial(run_text(text, exact_rig))
    t_con = _event(ev, "contact", finger="F1")["t_s"]
    after = s[s["t_s"] > t_con]
    assert len(after) > 60 and set(after["F1_mode"]) == {"force"}
    assert (after["F1_contact"] == 1).all()
    c = _event(ev, "contact", finger="F1")
    assert c["e_des_deg"] == pytest.approx(2 * 3.88)
    np.testing.assert_allclose(after["F1_ref_deg"], c["y_con_deg"] + 2 * 3.88)
    # the force loop converges: bending settles on y_con + e_des
    assert abs(after["F1_error_deg"].iloc[-1]) < 0.05


def test_hold_changes_the_setpoint_and_the_force_follows(run_text, exact_rig) -> None:
    text = grasp_f1(
        "hold",
        ["{kind: wait, id: low, duration_s: 6}", "{kind: hold, finger: F1, mu: 5, duration_s: 6}"],
        measures=(
            "low_N: {signal: F_N, reduce: last, to: {step: low, edge: end}}",
            "high_N: {signal: F_N, reduce: last}",
        ),
    )
    run = run_text(text, exact_rig)
    s, ev = _trial(run)
    c = _event(ev, "contact", finger="F1")
    assert s["F1_ref_deg"].iloc[-1] == pytest.approx(c["y_con_deg"] + 5 * 3.88)
    row = run.summary.iloc[0]
    assert row["high_N"] > 1.5 * row["low_N"] > 0


def test_release_vents_the_finger_to_idle(run_text, exact_rig) -> None:
    text = grasp_f1("rel", ["{kind: release, finger: F1}", "{kind: wait, duration_s: 2}"])
    s, ev = _trial(run_text(text, exact_rig))
    t_rel = _event(ev, "step_start", kind="release")["t_s"]
    after = s[s["t_s"] > t_rel]
    assert set(after["F1_mode"]) == {"idle"} and (after["F1_duty_pct"] == 0).all()


def test_non_blocking_steps_take_no_tick(run_text, exact_rig) -> None:
    text = grasp_f1(
        "nb",
        [
            "{kind: prompt, message: hi}",
            "{kind: hold, finger: F1, mu: 1}",
            "{kind: wait, duration_s: 1}",
        ],
    )
    _, ev = _trial(run_text(text, exact_rig))
    for kind in ("prompt", "hold"):
        assert (
            _event(ev, "step_start", kind=kind)["t_s"] == _event(ev, "step_end", kind=kind)["t_s"]
        )
    wait = _event(ev, "step_end", kind="wait")["t_s"] - _event(ev, "step_start", kind="wait")["t_s"]
    assert wait == pytest.approx(1.0)


def test_wait_for_contact_times_out_with_a_reason_and_the_sweep_goes_on(run_text) -> None:
    text = """
name: far
parameters: {y: 150}
sweep: {grid: {y: [400, 150]}}
object: {radius_mm: 20, x_mm: 0, y_mm: '${y}'}
steps:
  - kind: ramp
    finger: F1
    slope_deg_s: 4
  - kind: wait_for_contact
    finger: F1
    timeout_s: 15
"""
    run = run_text(text)
    assert list(run.summary["status"]) == ["failed", "completed"]
    assert "no contact on F1 within timeout_s = 15 s" in run.summary["reason"][0]
    assert run.status == "failed"
    s, ev = _trial(run, 0)
    assert s["t_s"].iloc[-1] == pytest.approx(15.0)
    assert ev[-1]["event"] == "trial_end" and ev[-1]["status"] == "failed"


def test_ramp_on_a_finger_in_contact_fails_the_trial(run_text, exact_rig) -> None:
    text = grasp_f1("bad", ["{kind: ramp, finger: F1, slope_deg_s: 1}"])
    run = run_text(text, exact_rig)
    assert run.summary["status"][0] == "failed"
    assert "F1 is in contact (force mode)" in run.summary["reason"][0]


def test_pull_blocks_until_the_arm_has_moved_the_distance(run_text, exact_rig) -> None:
    text = """
name: pull
steps:
  - kind: pull
    axis: -Y
    speed_mm_s: 50
    distance_mm: 30
"""
    s, ev = _trial(run_text(text, exact_rig))
    start, end = (
        _event(ev, "step_start", kind="pull")["t_s"],
        _event(ev, "step_end", kind="pull")["t_s"],
    )
    assert end - start == pytest.approx(30 / 50, abs=0.11)
    assert s["arm_y_mm"].iloc[-1] == pytest.approx(-30.0)
    np.testing.assert_array_less(-30.0 - 1e-9, s["arm_y_mm"])


def test_triangle_blocks_for_its_cycles_and_never_detects_contact(run_text, exact_rig) -> None:
    text = """
name: tri
steps:
  - kind: triangle
    finger: both
    amplitude_deg: 40
    period_s: 20
    cycles: 2
"""
    s, ev = _trial(run_text(text, exact_rig))
    assert s["t_s"].iloc[-1] == pytest.approx(40.0)
    assert s["F1_ref_deg"].max() == pytest.approx(40.0, abs=0.3)
    assert not any(e["event"] == "contact" for e in ev)


@pytest.mark.parametrize(
    ("policy", "statuses"), [("continue", ["failed", "completed"]), ("stop", ["failed"])]
)
def test_on_failure_continues_or_stops_the_sweep(run_text, policy, statuses) -> None:
    text = f"""
name: far
on_failure: {policy}
parameters: {{y: 150}}
sweep: {{grid: {{y: [400, 150]}}}}
object: {{radius_mm: 20, x_mm: 0, y_mm: '${{y}}'}}
steps:
  - kind: ramp
    finger: F1
    slope_deg_s: 4
  - kind: wait_for_contact
    finger: F1
    timeout_s: 15
"""
    run = run_text(text)
    assert list(run.summary["status"]) == statuses
    assert run.status == "failed"
    if policy == "stop":
        assert "stopped after trial 0 failed (on_failure: stop)" in run.manifest.reason
        assert "1 trials not run" in run.manifest.reason


DOWN = """
name: down
steps:
  - kind: ramp
    finger: F1
    slope_deg_s: 8
    to_deg: 40
    detect_contact: false
  - kind: wait
    duration_s: 7
  - kind: ramp
    id: down
    finger: F1
    slope_deg_s: 8
    to_deg: 20
  - kind: wait
    duration_s: 10
"""


def test_a_ramp_goes_down_to_a_target_below_the_present_bending(run_text, exact_rig) -> None:
    run = run_text(DOWN, exact_rig)
    assert run.status == "completed", run.manifest.reason
    s, ev = _trial(run)
    t0 = _event(ev, "step_start", id="down")["t_s"]
    falling = s[(s["t_s"] > t0) & (s["t_s"] <= t0 + 2.5)]
    np.testing.assert_allclose(falling["F1_ref_deg"], 40 - 8 * (falling["t_s"] - t0))
    assert s["F1_ref_deg"].iloc[-1] == 20
    assert abs(s["F1_y_deg"].iloc[-1] - 20) < 1  # the tracking loop follows it down
    assert "contact" not in {e["event"] for e in ev}  # a falling ramp detects nothing


def test_no_command_prints_a_traceback_for_a_down_ramp(tmp_path) -> None:
    from click.testing import CliRunner

    from softgrip_lab.cli import cli

    path = tmp_path / "down.yaml"
    path.write_text(DOWN)
    runner = CliRunner()
    plan = runner.invoke(cli, ["plan", str(path)])
    assert plan.exit_code == 0 and "completes" in plan.output, plan.output
    run = runner.invoke(cli, ["run", str(path), "--out", str(tmp_path / "run"), "--no-report"])
    assert run.exit_code == 0, run.output
    assert run.exception is None or isinstance(run.exception, SystemExit)
