"""``expect:`` and ``check:``: located validation (every sweep point), and what a band accepts."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.protocol.expectations import (
    Expectation,
    ExpectFailure,
    expectation_failures,
)
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.testing.protocols import grasp_protocol

# expect: starts on line 12, its first entry on line 13
BASE = grasp_protocol(
    "p",
    head=["parameters: {hi: 2}", "sweep: {grid: {hi: [0.5, 2]}}"],
    then=["{id: hold, kind: wait, duration_s: 2}"],
    measures=["peak_N: {signal: F_N, reduce: max}", "grip_N: {signal: F_N, reduce: mean}"],
)


def _problems(section: str) -> list[str]:
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(BASE + section, "p.yaml")
    return [str(p) for p in info.value.problems]


@pytest.mark.parametrize(
    ("section", "expected"),
    [
        (
            "expect:\n  peek_N: {min: 1}\n",
            ["p.yaml:13:3: expect: no measure 'peek_N'; did you mean 'peak_N'?"],
        ),
        (
            "expect:\n  force: {min: 1}\n",
            ["p.yaml:13:3: expect: no measure 'force'; the measures are: peak_N, grip_N"],
        ),
        (
            "expect:\n  peak_N: {min: 3, max: 2}\n",
            ["p.yaml:13:11: expect.peak_N: min = 3 is above max = 2"],
        ),
        (  # a band that is valid at one sweep point only
            'expect:\n  peak_N: {min: 1, max: "${hi}"}\n',
            ["p.yaml:13:11: expect.peak_N: min = 1 is above max = 0.5 (at hi = 0.5)"],
        ),
        (
            "expect:\n  grip_N: {}\n  peak_N: {rel: 0.1}\n",
            [
                "p.yaml:13:11: expect.grip_N: give min and/or max, or approx with rel and/or abs",
                "p.yaml:14:11: expect.peak_N: rel and abs are tolerances of approx: "
                "give approx too",
            ],
        ),
        (
            "expect:\n  peak_N: {approx: 2}\n",
            [
                "p.yaml:13:11: expect.peak_N: approx needs a tolerance: rel (e.g. 0.1 for 10 %) "
                "and/or abs"
            ],
        ),
        (
            "expect:\n  peak_N: {approx: 1, rel: -0.1}\n  grip_N: {min: 1, approx: 2, abs: 1}\n",
            [
                "p.yaml:13:28: expect.peak_N: rel = -0.1 is below the minimum of 0",
                "p.yaml:14:11: expect.grip_N: give min/max or approx (with rel/abs), not both",
            ],
        ),
        (
            "expect:\n  peak_N: {mini: 1}\n",
            ["p.yaml:13:12: expect.peak_N: unknown field 'mini'; did you mean 'min'?"],
        ),
        (
            "check: {trials: some}\n",
            ["p.yaml:12:17: check: trials 'some' is not one of all, one_per_point"],
        ),
    ],
)
def test_a_bad_expect_or_check_section_is_located(section: str, expected: list[str]) -> None:
    assert _problems(section) == expected


def test_expect_and_check_sections_validate() -> None:
    section = (
        "expect:\n  peak_N: {min: 0, max: '${hi}'}\n  grip_N: {approx: 1, rel: 0.5, abs: 0.1}\n"
        "check: {trials: all}\n"
    )
    loaded = load_protocol_text(BASE.replace("[0.5, 2]", "[1, 2]") + section, "p.yaml")
    assert loaded.model.check is not None and loaded.model.check.trials == "all"
    assert loaded.model.expect is not None and list(loaded.model.expect) == ["peak_N", "grip_N"]
    assert loaded.resolve({"hi": 1}).expect["peak_N"].max == 1  # type: ignore[index]
    assert load_protocol_text(BASE, "p.yaml").model.expect is None


@pytest.mark.parametrize(
    ("band", "inside", "outside"),
    [
        (Expectation(min=20, max=40), [20, 30, 40], [19.999, 40.001, math.nan]),
        (Expectation(min=20), [20, 1e9], [19.9, -math.inf]),
        (Expectation(max=-1), [-1, -1e9], [0]),
        # rel: 25 % of |2| = 0.5
        (Expectation(approx=2, rel=0.25), [1.5, 2, 2.5], [1.49, 2.51, math.nan]),
        # the larger tolerance wins, as in pytest.approx: abs 1 over rel 0.1 * 2
        (Expectation(approx=2, rel=0.1, abs=1), [1, 3], [0.99, 3.01]),
        (Expectation(approx=-4, rel=0.5), [-6, -2], [-1.9, -6.1]),
        (Expectation(approx=0, abs=0.5), [-0.5, 0.5], [0.6]),
    ],
)
def test_a_band_holds_inside_and_fails_outside(
    band: Expectation, inside: list[float], outside: list[float]
) -> None:
    assert all(band.holds(v) for v in inside)
    assert not any(band.holds(v) for v in outside)


def test_failures_name_the_value_and_the_bound_in_the_order_of_expect() -> None:
    expect = {
        "ratio": Expectation(approx=2, rel=0.25),
        "bend": Expectation(min=20, max=40),
        "ok": Expectation(min=0),
        "empty": Expectation(max=1),
    }
    got = expectation_failures(expect, {"bend": 45.25, "ratio": 2.6, "ok": 1.0, "empty": math.nan})
    assert got[:2] == [
        ExpectFailure("ratio", 2.6, "approx 2 (rel 0.25): 1.5..2.5"),
        ExpectFailure("bend", 45.25, "min 20, max 40"),
    ]
    assert len(got) == 3 and got[2].measure == "empty" and math.isnan(got[2].value)  # NaN != NaN
    assert [str(f) for f in got] == [
        "ratio = 2.6, expected approx 2 (rel 0.25): 1.5..2.5",
        "bend = 45.25, expected min 20, max 40",
        "empty = empty, expected max 1",
    ]
    assert expectation_failures(None, {"bend": 1.0}) == []


def test_the_json_schema_describes_expect_check_and_derived_measures() -> None:
    jsonschema = pytest.importorskip("jsonschema")
    import yaml

    from softgrip_lab.protocol.json_schema import protocol_json_schema

    schema = protocol_json_schema()
    example = Path(__file__).resolve().parents[2] / "examples" / "protocols" / "grasp_ratio.yaml"
    data = yaml.safe_load(example.read_text(encoding="utf-8"))
    validator = jsonschema.Draft202012Validator(schema)
    assert [e.message for e in validator.iter_errors(data)] == []
    assert {"Expectation", "CheckSection", "DerivedMeasure"} <= set(schema["$defs"])
    data["expect"]["ratio"]["tolerance"] = 1  # unknown field: refused by the schema too
    assert list(validator.iter_errors(data))
