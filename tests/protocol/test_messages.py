"""Tests of pydantic errors turned into located ``PATH:LINE:COL: message`` problems."""

from __future__ import annotations

import textwrap
from typing import Annotated, Literal, Optional, Union

import pytest
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from softgrip_lab.core.names import did_you_mean
from softgrip_lab.protocol.messages import problems_from_validation_error
from softgrip_lab.protocol.source import load_yaml

# --- small models following the protocol conventions --------------------------------------


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class Ramp(_Strict):
    """Ramp a finger's bending angle."""

    kind: Literal["ramp"]
    slope_deg_s: float = Field(
        gt=0, le=20, description="Ramp rate.", json_schema_extra={"unit": "deg/s"}
    )
    target_deg: float = Field(0, ge=-10, lt=90, json_schema_extra={"unit": "deg"})
    finger: Literal["F1", "F2", "both"] = "both"

    @model_validator(mode="after")
    def _not_thirteen(self) -> Ramp:
        if self.target_deg == 13:
            raise ValueError("target_deg 13 is reserved for calibration")
        return self


class Wait(_Strict):
    """Wait a while."""

    kind: Literal["wait"]
    duration_s: float = Field(ge=0, description="How long.", json_schema_extra={"unit": "s"})


class Hold(_Strict):
    """Hold a force."""

    kind: Literal["hold"]
    force_n: float = Field(gt=0, json_schema_extra={"unit": "N"})
    count: int = 1
    enabled: bool = True


Step = Annotated[Union[Ramp, Wait, Hold], Field(discriminator="kind")]  # noqa: UP007


class ObjectSpec(_Strict):
    """The object."""

    radius_mm: float = Field(gt=0, le=100, json_schema_extra={"unit": "mm"})

    @field_validator("radius_mm")
    @classmethod
    def _stocked(cls, value: float) -> float:
        if value == 42:
            raise ValueError("no 42 mm cylinder in stock")
        return value


class Protocol(_Strict):
    """A protocol."""

    name: str = Field(max_length=8)
    object: Optional[ObjectSpec] = None  # noqa: UP045
    steps: list[Step] = []
    first: Optional[Step] = None  # noqa: UP045
    gains: dict[str, float] = {}
    fingers: dict[Literal["F1", "F2"], int] = {}
    level: int | Literal["auto"] = "auto"
    forces: list[Annotated[float, Field(le=5, json_schema_extra={"unit": "N"})]] = []


def _problems(text: str) -> list[str]:
    doc = load_yaml(textwrap.dedent(text), "p.yaml")
    try:
        Protocol.model_validate(doc.data)
    except ValidationError as exc:
        return [str(p) for p in problems_from_validation_error(exc, doc, Protocol)]
    return []


def _one_step(body: str) -> str:
    """A protocol whose only step is ``body`` (YAML lines of the step mapping)."""
    return "name: t\nsteps:\n  - " + textwrap.indent(textwrap.dedent(body), "    ").lstrip()


# --- the message table --------------------------------------------------------------------

_CASES = [
    pytest.param(
        """\
        name: t
        steps:
          - kind: wait
            duration_s: 1
          - kind: ramp
            slope_deg_s: 5
          - kind: ramp
            slope_deg_s: 5
            slop_deg_s: 1
        """,
        ["p.yaml:9:5: steps[2] (ramp): unknown field 'slop_deg_s'; did you mean 'slope_deg_s'?"],
        id="extra-field-suggestion",
    ),
    pytest.param(
        "name: t\ncolour: red\n",
        [
            (
                "p.yaml:2:1: protocol: unknown field 'colour'; "
                "allowed: name, object, steps, first, gains, fingers, level, forces"
            )
        ],
        id="extra-field-allowed-list",
    ),
    pytest.param(
        "name: t\nobject: {radius_mm: 3, radus: 4}\n",
        ["p.yaml:2:24: object: unknown field 'radus'; did you mean 'radius_mm'?"],
        id="extra-field-nested",
    ),
    pytest.param(
        _one_step("kind: rmap\n"),
        ["p.yaml:3:11: steps[0]: unknown step kind 'rmap'; did you mean 'ramp'?"],
        id="unknown-kind",
    ),
    pytest.param(
        _one_step("kind: jump\n"),
        ["p.yaml:3:11: steps[0]: unknown step kind 'jump'; one of: ramp, wait, hold"],
        id="unknown-kind-no-match",
    ),
    pytest.param(
        "name: t\nsteps:\n  - {duration_s: 1}\n",
        ["p.yaml:3:5: steps[0]: missing 'kind'; one of: ramp, wait, hold"],
        id="missing-kind",
    ),
    pytest.param(
        "name: t\nsteps:\n  - 5\n",
        [
            (
                "p.yaml:3:5: steps[0]: 5 is not a mapping; "
                "expected a mapping with 'kind' (one of: ramp, wait, hold)"
            )
        ],
        id="step-not-a-mapping",
    ),
    pytest.param(
        _one_step("kind: ramp\n"),
        ["p.yaml:3:5: steps[0] (ramp): missing required field 'slope_deg_s'"],
        id="missing-field",
    ),
    pytest.param(
        "steps: []\n",
        ["p.yaml:1:1: protocol: missing required field 'name'"],
        id="missing-top-level",
    ),
    pytest.param(
        "name: t\nobject: {}\n",
        ["p.yaml:2:9: object: missing required field 'radius_mm'"],
        id="missing-nested",
    ),
    pytest.param(
        _one_step("kind: ramp\nslope_deg_s: 80\n"),
        ["p.yaml:4:18: steps[0] (ramp): slope_deg_s = 80 exceeds the limit of 20 deg/s"],
        id="le",
    ),
    pytest.param(
        _one_step("kind: ramp\nslope_deg_s: 5\ntarget_deg: 90\n"),
        ["p.yaml:5:17: steps[0] (ramp): target_deg = 90 must be below 90 deg"],
        id="lt",
    ),
    pytest.param(
        _one_step("kind: wait\nduration_s: -1\n"),
        ["p.yaml:4:17: steps[0] (wait): duration_s = -1 is below the minimum of 0 s"],
        id="ge",
    ),
    pytest.param(
        _one_step("kind: ramp\nslope_deg_s: 0\n"),
        ["p.yaml:4:18: steps[0] (ramp): slope_deg_s = 0 must be above 0 deg/s"],
        id="gt",
    ),
    pytest.param(
        "name: t\nobject:\n  radius_mm: 150.5\n",
        ["p.yaml:3:14: object: radius_mm = 150.5 exceeds the limit of 100 mm"],
        id="le-nested-float",
    ),
    pytest.param(
        "name: t\nforces: [1, 7]\n",
        ["p.yaml:2:13: forces[1]: 7 exceeds the limit of 5 N"],
        id="le-list-item-unit-from-annotated",
    ),
    pytest.param(
        _one_step("kind: ramp\nslope_deg_s: 5\nfinger: F3\n"),
        ["p.yaml:5:13: steps[0] (ramp): finger 'F3' is not one of F1, F2, both"],
        id="literal",
    ),
    pytest.param(
        _one_step("kind: ramp\nslope_deg_s: 5\nfinger: bth\n"),
        [
            (
                "p.yaml:5:13: steps[0] (ramp): finger 'bth' is not one of F1, F2, both; "
                "did you mean 'both'?"
            )
        ],
        id="literal-suggestion",
    ),
    pytest.param(
        _one_step("kind: wait\nduration_s: abc\n"),
        ["p.yaml:4:17: steps[0] (wait): duration_s = 'abc' is not a number"],
        id="float-parsing",
    ),
    pytest.param(
        _one_step("kind: hold\nforce_n: 1\ncount: many\nenabled: maybe\n"),
        [
            "p.yaml:5:12: steps[0] (hold): count = 'many' is not a whole number",
            "p.yaml:6:14: steps[0] (hold): enabled = 'maybe' is not a boolean (true or false)",
        ],
        id="int-and-bool-parsing",
    ),
    pytest.param(
        _one_step("kind: ramp\nslope_deg_s: .nan\n"),
        ["p.yaml:4:18: steps[0] (ramp): slope_deg_s = nan is not a finite number"],
        id="finite-number",
    ),
    pytest.param(
        _one_step("kind: ramp\nslope_deg_s: 5\ntarget_deg: 13\n"),
        ["p.yaml:3:5: steps[0] (ramp): target_deg 13 is reserved for calibration"],
        id="model-validator",
    ),
    pytest.param(
        "name: t\nobject:\n  radius_mm: 42\n",
        ["p.yaml:3:14: object.radius_mm: no 42 mm cylinder in stock"],
        id="field-validator",
    ),
    pytest.param(
        "name: t\nfirst: {kind: wait, duration_s: -2}\n",
        ["p.yaml:2:33: first (wait): duration_s = -2 is below the minimum of 0 s"],
        id="optional-tagged-union",
    ),
    pytest.param(
        "name: t\ngains: {kp: 1, ki: fast}\n",
        ["p.yaml:2:20: gains: ki = 'fast' is not a number"],
        id="dict-value",
    ),
    pytest.param(
        "name: t\nfingers:\n  F1: 1\n  F3: 2\n",
        ["p.yaml:4:3: fingers: key 'F3' is not one of F1, F2"],
        id="dict-key",
    ),
    pytest.param(
        "name: t\nlevel: high\n",
        ["p.yaml:2:8: protocol: level = 'high' should be a whole number or one of auto"],
        id="plain-union-merged",
    ),
    pytest.param(
        "name: a_long_name\n",
        ["p.yaml:1:7: protocol: name: String should have at most 8 characters"],
        id="generic-fallback",
    ),
]


@pytest.mark.parametrize(("text", "expected"), _CASES)
def test_messages(text: str, expected: list[str]) -> None:
    assert _problems(text) == expected


def test_several_problems_are_all_reported_sorted_by_position() -> None:
    problems = _problems(
        """\
        steps:
          - kind: wait
            duration_s: -1
          - kind: rmap
        name: t
        colour: red
        object: {radius_mm: 0}
        """
    )
    assert problems == [
        "p.yaml:3:17: steps[0] (wait): duration_s = -1 is below the minimum of 0 s",
        "p.yaml:4:11: steps[1]: unknown step kind 'rmap'; did you mean 'ramp'?",
        (
            "p.yaml:6:1: protocol: unknown field 'colour'; "
            "allowed: name, object, steps, first, gains, fingers, level, forces"
        ),
        "p.yaml:7:21: object: radius_mm = 0 must be above 0 mm",
    ]


def test_problems_in_an_aliased_step_point_at_the_anchor() -> None:
    problems = _problems(
        """\
        name: t
        steps:
          - &fast {kind: ramp, slope_deg_s: 80}
          - *fast
        """
    )
    message = "steps[{}] (ramp): slope_deg_s = 80 exceeds the limit of 20 deg/s"
    assert problems == [f"p.yaml:3:37: {message.format(0)}", f"p.yaml:3:37: {message.format(1)}"]


def test_a_merged_step_reports_the_overriding_value_where_it_is_written() -> None:
    problems = _problems(
        """\
        name: t
        first: &base {kind: ramp, slope_deg_s: 5}
        steps:
          - <<: *base
            slope_deg_s: 30
        """
    )
    assert problems == [
        "p.yaml:5:18: steps[0] (ramp): slope_deg_s = 30 exceeds the limit of 20 deg/s"
    ]


def test_root_name_is_configurable() -> None:
    doc = load_yaml("colour: red\n", "rig.yaml")
    with pytest.raises(ValidationError) as info:
        ObjectSpec.model_validate(doc.data)
    problems = problems_from_validation_error(info.value, doc, ObjectSpec, root="rig")
    assert [str(p) for p in problems] == [
        "rig.yaml:1:1: rig: missing required field 'radius_mm'",
        "rig.yaml:1:1: rig: unknown field 'colour'; allowed: radius_mm",
    ]


@pytest.mark.parametrize(
    ("name", "choices", "expected"),
    [
        ("slop_deg_s", ["slope_deg_s", "duration_s"], "; did you mean 'slope_deg_s'?"),
        ("rmap", ["ramp", "wait", "hold"], "; did you mean 'ramp'?"),
        ("zzz", ["ramp", "wait"], ""),
        ("x", [], ""),
        ("F3", ["F1", "F2", "both"], ""),  # 'F3' ~ 'F1' scores 0.5, under the 0.6 cutoff
    ],
)
def test_did_you_mean(name: str, choices: list[str], expected: str) -> None:
    assert did_you_mean(name, choices) == expected


def test_did_you_mean_accepts_any_iterable_of_names() -> None:
    assert did_you_mean("mu", {"mu_s": 1, "nu": 2}) == "; did you mean 'mu_s'?"  # 'nu' scores 0.5
    assert did_you_mean("speed", (n for n in ["sped", "other"])) == "; did you mean 'sped'?"
