"""``${...}`` expressions in fields and ``when:`` conditions on steps: checked like literals at
every sweep point, with located problems (issue 15, sections 1 and 3)."""

from __future__ import annotations

import json

import jsonschema
import pytest
import yaml

from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.protocol.json_schema import protocol_json_schema
from softgrip_lab.protocol.loader import load_protocol_text


def _problems(text: str) -> list[str]:
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(text, "p.yaml")
    return [str(p) for p in info.value.problems]


PULL = """\
name: p
parameters: {travel_mm: 50, slope: 8, label: abc, flag: true}
sweep:
  grid:
    travel_mm: [50, 100]
object: {radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: arm}
steps:
  - kind: ramp
    finger: both
    slope_deg_s: ${slope / 2}
  - kind: pull
    speed_mm_s: 50
    distance_mm: DISTANCE
"""


def _pull(distance: str) -> str:
    return PULL.replace("DISTANCE", distance)


def test_an_expression_field_is_the_number_at_each_sweep_point():
    loaded = load_protocol_text(_pull("${2 * travel_mm}"), "p.yaml")
    ramps = {p["travel_mm"]: loaded.resolve(p).steps[1].distance_mm for p in loaded.points()}  # type: ignore[attr-defined]
    assert ramps == {50: 100.0, 100: 200.0}
    assert loaded.resolve().steps[0].slope_deg_s == 4.0  # type: ignore[attr-defined]


def test_an_expression_is_limit_checked_at_every_sweep_point():
    assert _problems(_pull("${2 * travel_mm + 150}")) == [
        "p.yaml:13:18: steps[1] (pull): distance_mm = 350.0 exceeds the limit of 300 mm "
        "(at travel_mm = 100)"
    ]


@pytest.mark.parametrize(
    ("distance", "expected"),
    [
        (
            "${2 * travl_mm}",
            "p.yaml:13:24: steps[1] (pull): distance_mm '${2 * travl_mm}': unknown name "
            "'travl_mm'; did you mean 'travel_mm'?",
        ),
        (
            "${2 * label}",
            "p.yaml:13:24: steps[1] (pull): distance_mm '${2 * label}': parameter 'label' is "
            "'abc', not a number",
        ),
        (
            "${2 * flag}",
            "p.yaml:13:24: steps[1] (pull): distance_mm '${2 * flag}': parameter 'flag' is True, "
            "not a number",
        ),
        (
            "${travel_mm *}",
            "p.yaml:13:31: steps[1] (pull): distance_mm '${travel_mm *}': the expression ends "
            "too early: expected a number, a name or '('",
        ),
        (
            "${travel_mm / (travel_mm - 50)}",
            "p.yaml:13:18: steps[1] (pull): distance_mm '${travel_mm / (travel_mm - 50)}': "
            "evaluates to nan, not a finite number, with travel_mm=50.0",
        ),
        (
            "${travel_mm > 3}",
            "p.yaml:13:18: steps[1] (pull): distance_mm '${travel_mm > 3}': expected a number, "
            "not a condition",
        ),
        (
            "'${travel_mm} mm ${2 * travel_mm}'",
            "p.yaml:13:18: steps[1] (pull): distance_mm = '50 mm 100' is not a number",
        ),
    ],
)
def test_a_bad_expression_is_located_at_its_column(distance, expected):
    assert _problems(_pull(distance)) == [expected]


def test_an_integer_field_refuses_a_fractional_result():
    text = _pull("100").replace(
        "  - kind: pull",
        "  - {kind: triangle, finger: F1, amplitude_deg: 10, period_s: 2, "
        "cycles: '${travel_mm / 20}'}\n  - kind: pull",
    )
    problems = _problems(text)
    assert len(problems) == 1 and "cycles" in problems[0] and "2.5" in problems[0], problems


def test_expressions_inside_a_text_are_written_into_it():
    text = _pull("100").replace(
        "  - kind: pull", "  - {kind: prompt, message: 'pull ${2 * travel_mm} mm'}\n  - kind: pull"
    )
    loaded = load_protocol_text(text, "p.yaml")
    assert [loaded.resolve(p).steps[1].message for p in loaded.points()] == [  # type: ignore[attr-defined]
        "pull 100 mm",
        "pull 200 mm",
    ]


WHEN = """\
name: p
parameters: {preshape_deg: 0, label: abc}
sweep:
  grid:
    preshape_deg: [0, 10]
steps:
  - {kind: wait, id: pre, when: CONDITION, duration_s: 1}
  - {kind: wait, duration_s: 1}
"""


def _when(condition: str) -> str:
    return WHEN.replace("CONDITION", condition)


@pytest.mark.parametrize(
    "condition", ['"${preshape_deg} > 0"', '"${preshape_deg > 0}"', "preshape_deg > 0"]
)
def test_when_holds_per_sweep_point(condition):
    loaded = load_protocol_text(_when(condition), "p.yaml")
    skipped = {
        p["preshape_deg"]: [s.skipped for s in loaded.resolve(p).steps]  # type: ignore[attr-defined]
        for p in loaded.points()
    }
    assert skipped == {0: [True, False], 10: [False, False]}


@pytest.mark.parametrize(
    ("condition", "expected"),
    [
        (
            '"${preshap_deg} > 0"',
            "p.yaml:7:36: steps[0] (wait): when '${preshap_deg} > 0': unknown name "
            "'preshap_deg'; did you mean 'preshape_deg'?",
        ),
        (
            '"${preshape_deg}"',
            "p.yaml:7:34: steps[0] (wait): when '${preshape_deg}': expected a condition such as "
            "'x > 0', not a number",
        ),
        (
            '"label > 0"',
            "p.yaml:7:34: steps[0] (wait): when 'label > 0': parameter 'label' is 'abc', not a "
            "number",
        ),
        (
            '"${cycle} > 0"',
            "p.yaml:7:36: steps[0] (wait): when '${cycle} > 0': unknown name 'cycle'; ${cycle} "
            "exists only inside a repeat: block",
        ),
    ],
)
def test_a_bad_when_is_located(condition, expected):
    assert _problems(_when(condition)) == [expected]


def test_when_may_read_the_cycle_of_its_block():
    text = """\
name: p
steps:
  - repeat:
      times: 3
      steps:
        - {kind: wait, when: "${cycle} > 0", duration_s: 1}
"""
    loaded = load_protocol_text(text, "p.yaml")
    assert [s.skipped for s in loaded.resolve().steps] == [True, False, False]  # type: ignore[attr-defined]


def test_the_schema_takes_blocks_expressions_and_conditions():
    schema = protocol_json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(json.loads(json.dumps(schema)))
    data = yaml.safe_load(_pull("${2 * travel_mm}"))
    data["steps"] = [{"repeat": {"times": 2, "steps": data["steps"]}}]
    data["steps"][0]["repeat"]["steps"][0]["when"] = "${slope} > 1"
    assert list(validator.iter_errors(data)) == []
    data["steps"][0]["repeat"]["times"] = 0
    assert list(validator.iter_errors(data))
