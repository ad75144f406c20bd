"""Limits: the rig's hard limits, tightened (never loosened) by a protocol's ``limits:``; a
violation vents and aborts the trial naming the limit, the value and the unit; a protocol asking
for more than the limits allow fails validation, located."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
import pytest

from softgrip_lab.core.errors import LimitExceeded, ValidationFailed
from softgrip_lab.core.interfaces import Wrench
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.assembly import Reading
from softgrip_lab.rig.hard_limits import LimitChecker
from softgrip_lab.rig.rigfile import RigFile, RigLimits
from softgrip_lab.run.runner import run_loaded
from softgrip_lab.testing.protocols import grasp_protocol

GRASP = grasp_protocol(
    "limited", then_mu=4, before_steps=["{limits}"], then=["{kind: wait, duration_s: 3}"]
)
FREE = """\
name: free
{limits}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 20, to_deg: 80, detect_contact: false}
  - {kind: wait, duration_s: 5}
"""
PULL = """\
name: pulled
object: {radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: arm}
{limits}
steps:
  - {kind: pull, axis: -Y, speed_mm_s: 50, distance_mm: 120}
"""


def _run(template: str, limits: str, tmp_path: Path, rig: RigFile | None = None):
    text = template.replace("{limits}", limits)
    run = run_loaded(
        load_protocol_text(text, "p.yaml"), rig or RigFile(), "rig.yaml", tmp_path / "run"
    )
    trial = tmp_path / "run" / "trials" / "000"
    events = [json.loads(line) for line in (trial / "events.jsonl").read_text().splitlines()]
    return run, pd.read_csv(trial / "samples.csv"), events


@pytest.mark.parametrize(
    ("template", "limits", "message"),
    [
        (
            GRASP,
            "limits: {max_force_N: 0.005}",
            r"limits.max_force_N: force 0\.00[5-9]\d* N at t = [\d.]+ s "
            r"exceeds the limit of 0.005 N",
        ),
        (
            GRASP,
            "limits: {max_bending_deg: 20}",
            r"limits.max_bending_deg: F1 bending 2\d\.\d deg at t = [\d.]+ s "
            r"exceeds the limit of 20 deg",
        ),
        (
            GRASP,
            "limits: {max_trial_s: 3.5}",  # the steps need 3 s and the wait for contact
            r"limits.max_trial_s: the trial ran 3.6 s, above the limit of 3.5 s",
        ),
        (FREE, "limits: {max_duty_pct: 50}", None),
        (PULL, "limits: {max_arm_travel_mm: 150}", None),
    ],
)
def test_a_protocol_limit_aborts_and_vents(template, limits, message, tmp_path) -> None:
    run, samples, events = _run(template, limits, tmp_path)
    if message is None:  # limits the trial stays within: clamped or large enough
        assert run.summary["status"].iloc[0] == "completed"
        if "duty" in limits:
            assert samples["F1_duty_pct"].max() == pytest.approx(50)  # the ceiling is clamped
        return
    end = events[-1]
    assert end["event"] == "trial_end" and end["status"] == "aborted"
    assert pytest.approx(end["t_s"]) == samples["t_s"].iloc[-1]  # aborted on the tick it was seen
    assert re.fullmatch(message, end["reason"]), end["reason"]
    assert run.summary["status"].iloc[0] == "aborted"


def test_the_rig_limit_applies_without_a_protocol_limit(tmp_path) -> None:
    rig = RigFile.model_validate({"limits": {"max_force_N": 0.005}})
    _, _, events = _run(GRASP, "", tmp_path, rig)
    assert events[-1]["status"] == "aborted" and "limit of 0.005 N" in events[-1]["reason"]


def test_without_the_duty_limit_the_free_finger_goes_above_it(tmp_path) -> None:
    _, samples, _ = _run(FREE, "", tmp_path)
    assert samples["F1_duty_pct"].max() > 60  # so the clamped case above is a real test


def test_the_arm_travel_limit_stops_a_pull(tmp_path, monkeypatch) -> None:
    # three pulls of 100 mm under a 200 mm limit are refused before the run now
    # (tests/rig/test_rig_limits_runtime.py): here the arm goes 3 times as far as told
    from softgrip_lab.sim.drivers import SimArm

    real = SimArm.start_move
    monkeypatch.setattr(
        SimArm, "start_move", lambda self, axis, speed, dist: real(self, axis, speed, 3 * dist)
    )
    rig = RigFile.model_validate({"limits": {"max_arm_travel_mm": 200}})
    text = PULL.replace("{limits}", "").replace("distance_mm: 120", "distance_mm: 100")
    run = run_loaded(load_protocol_text(text, "p.yaml"), rig, "rig.yaml", tmp_path / "run")
    reason = run.summary["reason"].iloc[0]
    assert run.summary["status"].iloc[0] == "aborted"
    assert re.fullmatch(
        r"limits.max_arm_travel_mm: the arm travelled 20\d\.\d mm at t = "
        r"4\.\d+ s, beyond the limit of 200 mm",
        reason,
    ), reason


@pytest.mark.parametrize(
    ("template", "limits", "expected"),
    [
        (
            GRASP,
            "limits: {max_force_N: 8}",
            (
                "p.yaml:3:23: limits.max_force_N = 8 N loosens the rig's limit of 5 N "
                "(rig.yaml); a protocol may only tighten it"
            ),
        ),
        (
            PULL,
            "limits: {max_arm_speed_mm_s: 40}",
            (
                "p.yaml:5:40: steps[0] (pull): speed_mm_s = 50 exceeds the limit of 40 mm/s "
                "(limits.max_arm_speed_mm_s)"
            ),
        ),
        (
            PULL,
            "limits: {max_arm_travel_mm: 100}",
            (
                "p.yaml:5:57: steps[0] (pull): distance_mm = 120 exceeds the limit of 100 mm "
                "(limits.max_arm_travel_mm)"
            ),
        ),
    ],
)
def test_a_protocol_that_asks_too_much_fails_validation(
    template, limits, expected, tmp_path
) -> None:
    text = template.replace("{limits}", limits)
    with pytest.raises(ValidationFailed) as info:
        run_loaded(load_protocol_text(text, "p.yaml"), RigFile(), "rig.yaml", tmp_path / "run")
    assert [str(p) for p in info.value.problems] == [expected]
    assert not (tmp_path / "run").exists()


def test_a_swept_speed_beyond_the_rig_names_the_point(tmp_path) -> None:
    text = PULL.replace("{limits}", "parameters: {v: 50}\nsweep: {grid: {v: [50, 150]}}")
    text = text.replace("speed_mm_s: 50", "speed_mm_s: '${v}'")
    with pytest.raises(ValidationFailed) as info:
        run_loaded(load_protocol_text(text, "p.yaml"), RigFile(), "rig.yaml", tmp_path / "run")
    (problem,) = info.value.problems
    assert "speed_mm_s = 150 exceeds the limit of 100 mm/s" in str(problem)
    assert str(problem).endswith("(at v = 150)")


def test_validate_cli_reports_a_loosened_limit(tmp_path, sglab) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(GRASP.replace("{limits}", "limits: {max_force_N: 8}"))
    proc = sglab("validate", path, cwd=tmp_path)
    assert proc.returncode == 2
    assert "limits.max_force_N = 8 N loosens the rig's limit of 5 N" in proc.stderr + proc.stdout


# ----------------------------------------------------------------- the arm speed at run time


def _reading(y_mm: float) -> Reading:
    return Reading({"F1": 0.0, "F2": 0.0}, Wrench(0.0, 0.0, 0.0), (0.0, y_mm, 0.0), (0.0, 0.0))


def test_the_arm_speed_is_measured_from_its_positions() -> None:
    checker = LimitChecker(RigLimits(max_arm_speed_mm_s=30))
    for k in range(20):  # 3 mm per 0.1 s tick: exactly at the limit
        checker.check(round(0.1 * k, 9), _reading(-3.0 * k))
    fast = LimitChecker(RigLimits(max_arm_speed_mm_s=30))
    with pytest.raises(LimitExceeded) as info:
        for k in range(20):
            fast.check(round(0.1 * k, 9), _reading(-4.0 * k))
    assert info.value.reason == (
        "limits.max_arm_speed_mm_s: the arm moved at 40.0 mm/s at "
        "t = 0.10 s (over 0.10 s), above the limit of 30 mm/s"
    )


def test_an_arm_faster_than_commanded_is_stopped_by_the_speed_limit(tmp_path, monkeypatch) -> None:
    # a driver that moves the arm at twice the commanded speed (wrong units, a runaway arm):
    # validation saw 20 mm/s, below the limit; only the run can see 40
    from softgrip_lab.sim.drivers import SimArm

    real = SimArm.start_move
    monkeypatch.setattr(
        SimArm, "start_move", lambda self, axis, speed, dist: real(self, axis, 2 * speed, dist)
    )
    text = PULL.replace("{limits}", "limits: {max_arm_speed_mm_s: 30}").replace(
        "speed_mm_s: 50", "speed_mm_s: 20"
    )
    run, samples, events = _run(text, "", tmp_path)
    end = events[-1]
    assert end["event"] == "trial_end" and end["status"] == "aborted"
    assert re.fullmatch(
        r"limits.max_arm_speed_mm_s: the arm moved at 40\.0 mm/s at t = "
        r"[\d.]+ s \(over 0\.\d+ s\), above the limit of 30 mm/s",
        end["reason"],
    ), end
    assert run.summary["status"].iloc[0] == "aborted"
    assert samples["arm_y_mm"].abs().max() < 10  # stopped within a few ticks, not after 120 mm


def test_a_pull_at_the_speed_limit_completes(tmp_path) -> None:
    text = PULL.replace("{limits}", "limits: {max_arm_speed_mm_s: 50}")
    run, _, _ = _run(text, "", tmp_path)
    assert run.summary["status"].iloc[0] == "completed"
