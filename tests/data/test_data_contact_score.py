"""Contact detection scoring against hand-computed cases (data/contact_score.py)."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from softgrip_lab.data.contact_score import (
    Detection,
    Touch,
    detection_columns,
    detection_measures,
    protocol_detects,
    score_finger,
    scores_detection,
)
from softgrip_lab.steps.fingers import MoveToStep, RampStep


def test_a_detection_during_a_touch_has_its_latency_and_force() -> None:
    s = score_finger([Touch(6.8)], [Detection(8.1, 28.6, 0.017)], [])
    (d,) = s.detections
    assert not d.false and not d.late
    assert d.latency_s == pytest.approx(1.3)
    assert s.false_contacts == 0 and s.missed == 0
    cols = s.columns("F1")
    assert cols["F1_detect_latency_s"] == pytest.approx(1.3)
    assert cols["F1_detect_force_N"] == pytest.approx(0.017)
    assert cols["F1_false_contacts"] == 0.0 and cols["F1_missed"] == 0.0


def test_a_detection_before_any_touch_is_false() -> None:
    s = score_finger([], [Detection(2.2, 10.4, 0.0)], [])
    assert s.false_contacts == 1 and s.missed == 0
    cols = s.columns("F2")
    assert math.isnan(cols["F2_detect_latency_s"])  # a false detection has no latency
    assert cols["F2_detect_force_N"] == 0.0


def test_a_detection_after_the_touch_ended_is_false() -> None:
    s = score_finger([Touch(1.0, 3.0)], [Detection(3.0)], [])
    assert s.false_contacts == 1
    assert s.missed == 1  # and the touch from 1 to 3 s went unseen


def test_a_detection_on_the_touch_tick_has_zero_latency() -> None:
    s = score_finger([Touch(5.0)], [Detection(5.0)], [])
    assert s.detections[0].latency_s == 0.0 and s.false_contacts == 0


def test_a_detection_once_the_duty_saturated_is_missed_but_keeps_its_latency() -> None:
    # touched at 26.9 s, duty at its limit from 88.0 s, detected at 90.0 s
    s = score_finger([Touch(26.9)], [Detection(90.0, 85.6, 0.73)], [10.0, 88.0, 88.1])
    (d,) = s.detections
    assert d.late and not d.false
    assert d.latency_s == pytest.approx(63.1)
    assert s.missed == 1 and s.false_contacts == 0
    assert s.columns("F1")["F1_detect_force_N"] == pytest.approx(0.73)


def test_saturation_before_the_touch_does_not_count() -> None:
    s = score_finger([Touch(30.0)], [Detection(31.0)], [5.0, 6.0])
    assert s.missed == 0 and not s.detections[0].late


def test_a_watched_touch_without_detection_is_missed_at_the_trial_end() -> None:
    s = score_finger([Touch(10.0)], [], [])  # a wait_for_contact timeout ends the trial
    assert s.missed == 1 and s.false_contacts == 0
    assert math.isnan(s.columns("F1")["F1_detect_latency_s"])


def test_an_unwatched_touch_is_not_missed() -> None:
    s = score_finger([Touch(10.0, armed=False)], [], [])  # e.g. a move_to pre-shape
    assert s.missed == 0


def test_a_false_detection_then_a_touch_it_never_sees() -> None:
    # fires in free air at 2.2 s (force mode), later closes on the object, unarmed then
    s = score_finger([Touch(9.0, armed=False)], [Detection(2.2)], [])
    assert s.false_contacts == 1 and s.missed == 0


def test_two_touches_each_scored() -> None:
    touches = [Touch(1.0, 5.0), Touch(10.0)]
    s = score_finger(touches, [Detection(2.0), Detection(10.5)], [])
    assert [d.latency_s for d in s.detections] == pytest.approx([1.0, 0.5])
    assert s.missed == 0
    s = score_finger(touches, [Detection(10.5)], [])
    assert s.missed == 1  # the first touch ended unseen


def _events(*records: dict) -> list[dict]:
    return list(records)


def test_detection_measures_from_events_and_samples() -> None:
    events = _events(
        {"t_s": 0.0, "event": "trial_start"},
        {"t_s": 1.0, "event": "true_contact", "finger": "F1", "armed": True},
        {
            "t_s": 1.5,
            "event": "detection_truth",
            "finger": "F1",
            "in_contact": True,
            "normal_N": 0.02,
        },
        {"t_s": 1.5, "event": "contact", "finger": "F1", "y_con_deg": 30.0},
        {
            "t_s": 0.5,
            "event": "detection_truth",
            "finger": "F2",
            "in_contact": False,
            "normal_N": 0.0,
        },
        {"t_s": 0.5, "event": "contact", "finger": "F2", "y_con_deg": 9.0},
        {"t_s": 2.0, "event": "true_contact", "finger": "F2", "armed": False},
        {"t_s": 3.0, "event": "true_release", "finger": "F2"},
    )
    samples = pd.DataFrame(
        {"t_s": [0.0, 1.0, 2.0, 3.0], "F1_duty_pct": [0, 40, 100, 100], "F2_duty_pct": [0] * 4}
    )
    m = detection_measures(events, samples, 100.0)
    assert list(m) == detection_columns()
    assert m["F1_detect_latency_s"] == pytest.approx(0.5)
    assert m["F1_detect_force_N"] == pytest.approx(0.02)
    assert m["F1_false_contacts"] == 0.0 and m["F1_missed"] == 0.0
    assert m["F2_false_contacts"] == 1.0 and m["F2_missed"] == 0.0
    assert m["F2_detect_force_N"] == 0.0


def test_only_a_protocol_that_arms_the_detector_gets_the_columns() -> None:
    ramp = RampStep(finger="F1", slope_deg_s=4)
    quiet = RampStep(finger="F1", slope_deg_s=4, detect_contact=False)
    move = MoveToStep(finger="F1", bending_deg=30, slope_deg_s=4, timeout_s=10)
    assert protocol_detects([move, ramp]) and not protocol_detects([move, quiet])
    assert scores_detection(True, [ramp]) and not scores_detection(False, [ramp])
