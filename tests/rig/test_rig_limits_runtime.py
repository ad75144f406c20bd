"""Every limit of the rig's ``limits:`` section is enforced while a trial runs (issue 13, §2).

For each one, a twin trial that validates (nothing in the protocol asks for more than the limit)
goes beyond it only at run time, through a stand-in device or controller that misbehaves
(``softgrip_lab.testing.limit_cases``). The trial must end ``aborted`` on the tick the limit goes,
with a reason naming the limit, the value and the unit; the valves vented after the last duty
command (every duty 0); and the duty beyond the duty limit never reach the valves.
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import pandas as pd
import pytest

from softgrip_lab.control.finger import FingerController
from softgrip_lab.preflight.limit_gate import limit_problems
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import load_rig_text
from softgrip_lab.run.runner import run_loaded
from softgrip_lab.testing import limit_cases as standins

FREE = """\
name: free
limits: LIMITS
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 20, to_deg: 40, detect_contact: false}
  - {kind: wait, duration_s: 4}
"""
GRASP = """\
name: grasp
object: {radius_mm: 20, x_mm: 0, y_mm: 150, mount: loadcell}
limits: LIMITS
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 20}
  - {kind: wait_for_contact, finger: F1, timeout_s: 20, then_mu: 4}
  - {kind: wait, duration_s: 3}
"""
PULL = """\
name: pulled
object: {radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: arm}
limits: LIMITS
steps:
  - {kind: pull, axis: -Y, speed_mm_s: 20, distance_mm: 20}
"""


def _rig(bending: str = "{driver: sim}", arm: str = "{driver: sim}"):
    return load_rig_text(
        f"devices:\n  bending: {bending}\n  arm: {arm}\n  valves: {{driver: standin_recording}}\n",
        "standin-rig.yaml",
    )


@pytest.fixture(autouse=True)
def _clear() -> None:
    standins.clear()


def _run(template: str, limits: str, rig, tmp_path: Path):
    loaded = load_protocol_text(template.replace("LIMITS", limits), "p.yaml")
    rig_file, rig_path = rig, "standin-rig.yaml"
    assert limit_problems(loaded, rig_file, rig_path) == []  # nothing knowable before the run
    run = run_loaded(loaded, rig_file, rig_path, tmp_path / "run")
    trial = tmp_path / "run" / "trials" / "000"
    events = [json.loads(line) for line in (trial / "events.jsonl").read_text().splitlines()]
    return run, pd.read_csv(trial / "samples.csv"), events[-1]


def _aborted(run, samples, end, pattern: str, last_sample_s: float = 0.0) -> None:
    """Aborted at ``end``, its last sample ``last_sample_s`` before (a tick never written)."""
    assert end["event"] == "trial_end" and end["status"] == "aborted", end
    assert re.fullmatch(pattern, end["reason"]), end["reason"]
    assert pytest.approx(end["t_s"] - last_sample_s) == samples["t_s"].iloc[-1]  # that tick
    assert run.summary["status"].iloc[0] == "aborted"
    (board,) = standins.BOARDS
    assert board.vented_last, board.commands[-3:]


CASES = {
    "bending": (
        FREE,
        "{max_bending_deg: 60}",
        (("{driver: standin_high, offset_deg: 30, at_s: 3}"), "{driver: sim}"),
        (
            r"limits.max_bending_deg: F1 bending 7\d\.\d deg at t = 3\.00 s exceeds the "
            r"limit of 60 deg"
        ),
    ),
    "force": (
        GRASP,
        "{max_force_N: 0.005}",
        ("{driver: sim}", "{driver: sim}"),
        (
            r"limits.max_force_N: force 0\.0\d+ N at t = [\d.]+ s exceeds the limit of "
            r"0.005 N"
        ),
    ),
    "arm-travel": (
        PULL,
        "{max_arm_travel_mm: 30}",
        ("{driver: sim}", ("{driver: standin_runaway, distance_factor: 3}")),
        (
            r"limits.max_arm_travel_mm: the arm travelled 3\d\.\d mm at t = [\d.]+ s, "
            r"beyond the limit of 30 mm"
        ),
    ),
    "arm-speed": (
        PULL,
        "{max_arm_speed_mm_s: 30}",
        ("{driver: sim}", ("{driver: standin_runaway, speed_factor: 2}")),
        (
            r"limits.max_arm_speed_mm_s: the arm moved at 40\.0 mm/s at t = [\d.]+ s "
            r"\(over 0\.\d+ s\), above the limit of 30 mm/s"
        ),
    ),
    "trial-duration": (
        PULL,
        "{max_trial_s: 2}",
        ("{driver: sim}", ("{driver: standin_runaway, speed_factor: 0.25}")),
        r"limits.max_trial_s: the trial ran 2\.1 s, above the limit of 2 s",
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_limit_gone_only_at_run_time_aborts_vents_and_names_it(case: str, tmp_path) -> None:
    template, limits, (bending, arm), pattern = CASES[case]
    run, samples, end = _run(template, limits, _rig(bending, arm), tmp_path)
    _aborted(run, samples, end, pattern)


def test_a_duty_beyond_the_limit_aborts_before_the_valves_see_it(tmp_path, monkeypatch) -> None:
    # the controllers clamp to the duty limit; a controller that does not (a bug, a plug-in)
    # is caught before its duty is written
    real = FingerController.update

    def overdriven(self, y, t_s):
        out = real(self, y, t_s)
        return dataclasses.replace(out, duty_pct=out.duty_pct + 40) if t_s >= 1.0 else out

    monkeypatch.setattr(FingerController, "update", overdriven)
    run, samples, end = _run(FREE, "{max_duty_pct: 60}", _rig(), tmp_path)
    _aborted(
        run,
        samples,
        end,
        r"limits.max_duty_pct: F\d duty \d+\.\d % at t = 1\.00 s "
        r"exceeds the limit of 60 %",
        last_sample_s=0.1,
    )
    (board,) = standins.BOARDS
    duties = [d for kind, cmd in board.commands if kind == "duty" for d in cmd.values()]
    assert duties and max(duties) <= 60  # the duty beyond the limit was never written


def test_within_the_limits_the_same_stand_ins_complete(tmp_path) -> None:
    """The stand-ins themselves do not abort a trial: the limits do."""
    run, _, end = _run(
        PULL,
        "{max_arm_speed_mm_s: 50}",
        _rig(arm="{driver: standin_runaway, speed_factor: 2}"),
        tmp_path,
    )
    assert end["status"] == "completed" and run.summary["status"].iloc[0] == "completed"
    assert standins.BOARDS[0].vented_last


def test_an_arm_without_a_position_at_first_still_has_its_travel_checked() -> None:
    # the start of the travel is the first position the arm gives, not a NaN that would make
    # every later distance NaN (and never beyond the limit)
    from softgrip_lab.core.errors import LimitExceeded
    from softgrip_lab.core.interfaces import Wrench
    from softgrip_lab.rig.assembly import Reading
    from softgrip_lab.rig.hard_limits import LimitChecker
    from softgrip_lab.rig.rigfile import RigLimits

    checker = LimitChecker(RigLimits(max_arm_travel_mm=30, max_arm_speed_mm_s=1000))
    nan = float("nan")
    with pytest.raises(
        LimitExceeded,
        match=r"^limits.max_arm_travel_mm: the arm travelled "
        r"40\.0 mm at t = 0\.50 s, beyond the limit of 30 mm$",
    ):
        for k, y in enumerate([nan, nan, 0.0, -10.0, -20.0, -40.0]):
            checker.check(
                round(0.1 * k, 9),
                Reading({"F1": 0.0, "F2": 0.0}, Wrench(0, 0, 0), (0.0, y, 0.0), (0.0, 0.0)),
            )
