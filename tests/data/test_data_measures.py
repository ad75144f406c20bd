"""Measures: windows bounded by steps, events and times; reductions against hand computation."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from softgrip_lab.data.measures import evaluate_measures
from softgrip_lab.protocol.models import Measure

STEPS = [
    SimpleNamespace(kind="ramp", id=None),
    SimpleNamespace(kind="wait", id="hold"),
    SimpleNamespace(kind="pull", id=None),
]
EVENTS = [
    {"event": "step_start", "t_s": 0.0, "index": 0},
    {"event": "step_end", "t_s": 0.0, "index": 0},
    {"event": "step_start", "t_s": 0.0, "index": 1},
    {"event": "contact", "t_s": 0.3, "finger": "F1"},
    {"event": "step_end", "t_s": 0.5, "index": 1},
    {"event": "step_start", "t_s": 0.5, "index": 2},
    {"event": "step_end", "t_s": 0.9, "index": 2},
]
SAMPLES = pd.DataFrame(
    {"t_s": np.round(np.arange(10) * 0.1, 9), "Fy_N": [0, 1, -4, 2, 3, np.nan, 5, -6, 7, 8.0]}
)


def m(**kw) -> Measure:
    return Measure.model_validate({"signal": "Fy_N", **kw})


@pytest.mark.parametrize(
    ("measure", "expected"),
    [
        (m(reduce="max"), 8.0),
        (
            m(
                reduce="max_abs",
                **{"from": {"step": "pull"}, "to": {"step": "pull", "edge": "end"}},
            ),
            8.0,
        ),
        (
            m(
                reduce="max_abs",
                **{
                    "from": {"step": "pull"},
                    "to": {"step": "pull", "edge": "end", "offset_s": -0.1},
                },
            ),
            7.0,
        ),
        (m(reduce="mean", to={"step": "hold", "edge": "end"}), (0 + 1 - 4 + 2 + 3) / 5),
        (m(reduce="last", to={"event": "contact", "finger": "F1"}), 2.0),
        (m(reduce="first", **{"from": {"event": "contact", "finger": "F1", "offset_s": 0.1}}), 3.0),
        (
            m(reduce="percentile", q=80, abs=True, **{"from": {"t_s": 0.6}}),
            float(np.percentile([5, 6, 7, 8], 80)),
        ),
        (m(reduce="delta", **{"from": {"t_s": 0.1}, "to": {"t_s": 0.3}}), 2.0 - 1.0),
        (m(reduce="std", **{"from": {"t_s": 0.6}}), float(np.std([5, -6, 7, 8], ddof=1))),
        (m(reduce="min"), -6.0),
    ],
)
def test_reductions_over_windows(measure: Measure, expected: float) -> None:
    got = evaluate_measures({"x": measure}, SAMPLES, EVENTS, STEPS)["x"]
    assert got == pytest.approx(expected)


def test_a_window_whose_event_never_happened_is_nan() -> None:
    measure = m(reduce="max", **{"from": {"event": "contact", "finger": "F2"}})
    assert math.isnan(evaluate_measures({"x": measure}, SAMPLES, EVENTS, STEPS)["x"])


def test_an_empty_window_is_nan() -> None:
    measure = m(reduce="mean", **{"from": {"t_s": 5.0}})
    assert math.isnan(evaluate_measures({"x": measure}, SAMPLES, EVENTS, STEPS)["x"])
