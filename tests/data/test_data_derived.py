"""Derived measures in :func:`evaluate_measures`: computed after the plain ones, in place."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd

from softgrip_lab.data.measures import evaluate_measures
from softgrip_lab.protocol.derived import DerivedMeasure
from softgrip_lab.protocol.models import Measure

STEPS = [SimpleNamespace(kind="wait", id="hold")]
EVENTS = [
    {"event": "step_start", "t_s": 0.0, "index": 0},
    {"event": "step_end", "t_s": 0.5, "index": 0},
]
FY = np.array([0, 1, -4, 2, 3, np.nan, 5, -6, 7, 8.0])
SAMPLES = pd.DataFrame({"t_s": np.round(np.arange(10) * 0.1, 9), "Fy_N": FY})


def test_derived_measures_read_plain_ones_and_parameters_in_declaration_order() -> None:
    measures = {
        "ratio": DerivedMeasure(expr="peak / hold_mean"),
        "peak": Measure(signal="Fy_N", reduce="max"),
        "hold_mean": Measure.model_validate(
            {"signal": "Fy_N", "reduce": "mean", "to": {"step": "hold", "edge": "end"}}
        ),
        "scaled": DerivedMeasure(expr="ratio * mu - 1"),
    }
    got = evaluate_measures(measures, SAMPLES, EVENTS, STEPS, params={"mu": 3, "label": "x"})
    assert list(got) == ["ratio", "peak", "hold_mean", "scaled"]
    hold = np.nanmean(FY[:6])  # samples at t <= 0.5 s
    assert got["peak"] == np.nanmax(FY)
    assert math.isclose(got["hold_mean"], hold)
    assert math.isclose(got["ratio"], np.nanmax(FY) / hold)
    assert math.isclose(got["scaled"], np.nanmax(FY) / hold * 3 - 1)


def test_a_derived_measure_of_an_empty_window_is_empty() -> None:
    measures = {
        "never": Measure.model_validate({"signal": "Fy_N", "reduce": "max", "from": {"t_s": 50}}),
        "twice": DerivedMeasure(expr="2 * never"),
    }
    got = evaluate_measures(measures, SAMPLES, EVENTS, STEPS)
    assert math.isnan(got["never"]) and math.isnan(got["twice"])
