"""A measure window that cannot hold samples is an error where validation can know it, and a
``measure_warning`` event in events.jsonl where only the run can (issue 12, section 5)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.runner import run_loaded
from softgrip_lab.testing.protocols import grasp_protocol

# the measure on line 8: the expected locations count on it
BASE = grasp_protocol("p", then=["{id: hold, kind: wait, duration_s: 2}"], measures=["m: MEASURE"])


def _problems(measure: str) -> list[str]:
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(BASE.replace("MEASURE", measure), "p.yaml")
    return [str(p) for p in info.value.problems]


@pytest.mark.parametrize(
    ("measure", "expected"),
    [
        (
            "{signal: Fy_N, reduce: max, q: 80}",
            "p.yaml:8:37: measures.m: q = 80 is used only with reduce: percentile, "
            "not with reduce: max; remove q or use reduce: percentile",
        ),
        (
            "{signal: Fy_N, reduce: max, from: {t_s: 5}, to: {t_s: 3}}",
            "p.yaml:8:54: measures.m: the window is reversed: from t = 5 s to t = 3 s; "
            "it would hold no samples",
        ),
        (
            "{signal: Fy_N, reduce: max, from: {t_s: 1, offset_s: 3}, to: {t_s: 2}}",
            "p.yaml:8:67: measures.m: the window is reversed: from t = 4 s to t = 2 s; "
            "it would hold no samples",
        ),
        (
            "{signal: Fy_N, reduce: max, from: {step: hold, offset_s: 1}, to: {step: hold}}",
            "p.yaml:8:71: measures.m: the window is reversed: from hold start +1 s to hold start; "
            "it would hold no samples",
        ),
        (
            "{signal: Fy_N, reduce: max, from: {step: hold, edge: end}, "
            "to: {step: hold, offset_s: -1}}",
            "p.yaml:8:69: measures.m: the window is reversed: from hold end to hold start -1 s; "
            "it would hold no samples",
        ),
        (
            "{signal: Fy_N, reduce: max, from: {event: contact, finger: F1, offset_s: 1}, "
            "to: {event: contact, finger: F1}}",
            "p.yaml:8:87: measures.m: the window is reversed: from F1 contact +1 s to F1 contact; "
            "it would hold no samples",
        ),
    ],
)
def test_a_window_known_to_be_empty_is_a_located_error(measure: str, expected: str) -> None:
    assert _problems(measure) == [expected]


@pytest.mark.parametrize(
    "measure",
    [
        "{signal: Fy_N, reduce: percentile, q: 80}",
        # one instant: a sample
        "{signal: Fy_N, reduce: max, from: {step: hold}, to: {step: hold}}",
        "{signal: Fy_N, reduce: max, from: {step: hold}, to: {step: hold, edge: end}}",
        "{signal: Fy_N, reduce: max, from: {t_s: 1}, to: {step: hold, offset_s: -5}}",  # run-time
    ],
)
def test_windows_that_may_hold_samples_validate(measure: str) -> None:
    load_protocol_text(BASE.replace("MEASURE", measure), "p.yaml")


@pytest.mark.parametrize(
    ("measure", "expected"),
    [
        # steps run in order: the hold (a 2 s wait) ends after the ramp starts
        (
            "{signal: Fy_N, reduce: max, from: {step: hold, edge: end}, to: {step: ramp}}",
            "from steps[2] end to the earlier steps[0] start",
        ),
        (
            "{signal: Fy_N, reduce: max, from: {step: hold}, to: {step: wait_for_contact, "
            "edge: end, offset_s: -0.5}}",
            "from steps[2] start to the earlier steps[1] end -0.5 s",
        ),
    ],
)
def test_a_window_ending_at_an_earlier_step_is_a_located_error(measure: str, expected: str) -> None:
    (problem,) = _problems(measure)
    assert problem.startswith("p.yaml:8:") and "measures.m: the window is reversed: " in problem
    assert expected in problem and problem.endswith("it would hold no samples")


@pytest.mark.parametrize(
    "measure",
    [
        # the contact step may end at once (contact already made): one instant, one sample
        "{signal: Fy_N, reduce: max, from: {step: hold}, to: {step: wait_for_contact, edge: end}}",
        "{signal: Fy_N, reduce: max, from: {step: hold, edge: end}, to: {step: ramp, offset_s: 9}}",
        "{signal: Fy_N, reduce: max, from: {step: ramp}, to: {step: hold, edge: end}}",
    ],
)
def test_windows_across_steps_that_may_hold_samples_validate(measure: str) -> None:
    load_protocol_text(BASE.replace("MEASURE", measure), "p.yaml")


def _warnings(measure: str, tmp_path: Path) -> tuple[list[dict], str]:
    text = BASE.replace("MEASURE", measure)
    run = run_loaded(load_protocol_text(text, "p.yaml"), RigFile(), "rig.yaml", tmp_path / "run")
    lines = (tmp_path / "run" / "trials" / "000" / "events.jsonl").read_text().splitlines()
    events = [json.loads(line) for line in lines]
    return [e for e in events if e["event"] == "measure_warning"], str(run.summary["m"].iloc[0])


@pytest.mark.parametrize(
    ("measure", "why"),
    [
        (
            "{signal: Fy_N, reduce: max, from: {event: contact, finger: F2}}",
            "the window bound 'F2 contact' never happened in this trial; the value is empty",
        ),
        (
            "{signal: Fy_N, reduce: max, from: {t_s: 1000}}",
            r"the window from 't = 1000 s' \(t = 1000.00 s\) to 'trial end' \(t = \d+\.\d\d s\) is "
            "reversed; the value is empty",
        ),
        (
            "{signal: F1_y_deg, reduce: max, from: {step: hold, offset_s: 0.01}, "
            "to: {step: hold, offset_s: 0.02}}",
            r"the window from t = \d+\.\d\d s to t = \d+\.\d\d s "
            r"holds no samples; the value is empty",
        ),
    ],
)
def test_a_window_found_empty_at_run_time_is_a_warning_event(measure, why, tmp_path) -> None:
    import re

    warnings, value = _warnings(measure, tmp_path)
    assert value == "nan"
    (warning,) = warnings
    assert warning["measure"] == "m" and re.fullmatch(why, warning["reason"]), warning


def test_a_force_window_between_two_ticks_reduces_over_the_load_cells_samples(tmp_path) -> None:
    """10 ms inside one 100 ms tick: no tick, but ten forces.csv rows; a value, no warning."""
    warnings, value = _warnings(
        "{signal: Fy_N, reduce: max, from: {step: hold, offset_s: 0.01}, "
        "to: {step: hold, offset_s: 0.02}}",
        tmp_path,
    )
    assert warnings == [] and value != "nan"


def test_a_window_with_samples_gives_no_warning(tmp_path) -> None:
    warnings, value = _warnings("{signal: Fy_N, reduce: max, from: {step: hold}}", tmp_path)
    assert warnings == [] and value != "nan"


def test_a_window_found_empty_at_run_time_is_noted_in_the_report(tmp_path) -> None:
    from softgrip_lab.report import write_reports

    _warnings("{signal: Fy_N, reduce: max, from: {event: contact, finger: F2}}", tmp_path)
    notes = write_reports(tmp_path / "run")
    assert (
        "measure m: no value in 1 completed trial(s) (first: trial 0: the window bound "
        "'F2 contact' never happened in this trial; the value is empty)"
    ) in notes


def test_a_report_of_measures_with_values_has_no_such_note(tmp_path) -> None:
    from softgrip_lab.report.view import load_view

    _warnings("{signal: Fy_N, reduce: max, from: {step: hold}}", tmp_path)
    assert not [n for n in load_view(tmp_path / "run").notes if n.startswith("measure ")]
