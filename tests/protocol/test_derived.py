"""Derived measures (``ratio: {expr: ...}``): validated with located messages, computed in order."""

from __future__ import annotations

import math

import pytest

from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.protocol.derived import DerivedMeasure, derived_values
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.protocol.models import Measure
from softgrip_lab.testing.protocols import grasp_protocol

# the derived measure is on line 11, and its text starts at column 14 when quoted
BASE = grasp_protocol(
    "p",
    head=["parameters: {mu: 2, label: abc, flag: true}"],
    then=["{id: hold, kind: wait, duration_s: 2}"],
    measures=[
        "grip_N: {signal: F_N, reduce: mean, from: {step: hold}}",
        "peak_N: {signal: F_N, reduce: max}",
        "r: EXPR",
    ],
)


def _problems(expr: str, extra: str = "") -> list[str]:
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(BASE.replace("EXPR", expr) + extra, "p.yaml")
    return [str(p) for p in info.value.problems]


@pytest.mark.parametrize(
    ("expr", "expected"),
    [
        (
            '{expr: "peak_N / grip_n"}',
            "p.yaml:11:23: measures.r.expr: unknown name 'grip_n'; did you mean 'grip_N'?",
        ),
        (  # unquoted: the column is the text's own
            "{expr: peak_N / grip_n}",
            "p.yaml:11:22: measures.r.expr: unknown name 'grip_n'; did you mean 'grip_N'?",
        ),
        ('{expr: "peak_N ^ 2"}', "p.yaml:11:21: measures.r.expr: '^' is not a power; write '**'"),
        (
            '{expr: "peak_N > grip_N"}',
            "p.yaml:11:14: measures.r.expr: expected arithmetic (a number), not a condition",
        ),
        (
            '{expr: "peak_N * label"}',
            "p.yaml:11:23: measures.r.expr: parameter 'label' is 'abc', not a number",
        ),
        (
            '{expr: "peak_N * flag"}',
            "p.yaml:11:23: measures.r.expr: parameter 'flag' is True, not a number",
        ),
        (
            '{expr: "sqrt(peak_N, 2)"}',
            "p.yaml:11:14: measures.r.expr: sqrt() takes exactly 1 argument, got 2",
        ),
    ],
)
def test_a_bad_derived_measure_is_located_at_its_column(expr: str, expected: str) -> None:
    assert _problems(expr) == [expected]


def test_a_name_both_measure_and_parameter_is_refused() -> None:
    text = BASE.replace("label: abc", "peak_N: 3").replace("EXPR", '{expr: "2 * peak_N"}')
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(text, "p.yaml")
    assert [str(p) for p in info.value.problems] == [
        "p.yaml:11:18: measures.r.expr: 'peak_N' is both a measure and a parameter; rename one"
    ]


def test_a_cycle_of_derived_measures_is_refused_naming_it() -> None:
    extra = '  s: {expr: "2 * t"}\n  t: {expr: "r + peak_N"}\n'
    assert _problems('{expr: "s / grip_N"}', extra) == [
        "p.yaml:11:14: measures.r.expr: derived measures form a cycle: r -> s -> t -> r"
    ]


def test_a_derived_measure_takes_no_window_or_signal_fields() -> None:
    problems = _problems('{expr: "peak_N / grip_N", reduce: max}')
    assert len(problems) == 1 and problems[0].startswith("p.yaml:11:")
    assert "reduce" in problems[0]


def test_derived_measures_validate_and_keep_their_declaration_order() -> None:
    text = BASE.replace("EXPR", '{expr: "peak_N / grip_N"}') + '  r2: {expr: "r * mu"}\n'
    loaded = load_protocol_text(text, "p.yaml")
    measures = loaded.model.measures
    assert list(measures) == ["grip_N", "peak_N", "r", "r2"]
    assert isinstance(measures["r"], DerivedMeasure) and measures["r"].expr == "peak_N / grip_N"
    assert isinstance(measures["peak_N"], Measure)


def _derived(**texts: str) -> dict[str, DerivedMeasure]:
    return {name: DerivedMeasure(expr=text) for name, text in texts.items()}


def test_derived_values_follow_dependencies_and_read_parameters() -> None:
    measures = {
        "total": _derived(total="ratio * mu + 1")["total"],  # reads a later derived measure
        "ratio": _derived(ratio="peak / grip")["ratio"],
        "root": _derived(root="sqrt(abs(grip - peak))")["root"],
    }
    got = derived_values(measures, {"peak": 6.0, "grip": 2.0}, {"mu": 4, "label": "x"})
    assert got == {"total": 13.0, "ratio": 3.0, "root": 2.0}


@pytest.mark.parametrize(
    ("expr", "values"),
    [
        ("peak / grip", {"peak": 1.0, "grip": 0.0}),  # no real result
        ("peak / grip", {"peak": math.nan, "grip": 1.0}),  # an empty measure
        ("log(grip)", {"peak": 1.0, "grip": -1.0}),
    ],
)
def test_a_derived_measure_without_a_real_result_is_empty(
    expr: str, values: dict[str, float]
) -> None:
    assert math.isnan(derived_values(_derived(r=expr), values, {})["r"])


def test_no_derived_measures_give_nothing() -> None:
    assert derived_values({"peak": Measure(signal="F_N", reduce="max")}, {"peak": 1.0}, {}) == {}


def test_a_parameter_missing_in_a_trial_leaves_the_derived_measure_empty() -> None:
    got = derived_values(_derived(r="peak * mu", s="peak + 1"), {"peak": 2.0}, {"mu": "high"})
    assert math.isnan(got["r"]) and got["s"] == 3.0
