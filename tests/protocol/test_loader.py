"""The protocol loader: broken snippets -> exact located messages; parameters; sweeps."""

from __future__ import annotations

import pytest

from softgrip_lab.core.errors import ConfigError, ValidationFailed
from softgrip_lab.protocol.loader import load_protocol, load_protocol_text, parse_overrides

HEAD = "name: p\nparameters: {mu: 0}\n"
RAMP = "steps:\n  - kind: ramp\n    finger: F1\n    slope_deg_s: 4\n"

CASES = [
    # (protocol text, expected problem lines)
    (
        HEAD + "steps:\n  - kind: rmap\n    finger: F1\n",
        ["p.yaml:4:11: steps[0]: unknown step kind 'rmap'; did you mean 'ramp'?"],
    ),
    (
        HEAD + "steps:\n  - kind: ramp\n    finger: F1\n    slope_deg_s: 80\n",
        ["p.yaml:6:18: steps[0] (ramp): slope_deg_s = 80 exceeds the limit of 20 deg/s"],
    ),
    (
        HEAD + "steps:\n  - kind: ramp\n    finger: F1\n    slop_deg_s: 4\n",
        [
            "p.yaml:4:5: steps[0] (ramp): missing required field 'slope_deg_s'",
            "p.yaml:6:5: steps[0] (ramp): unknown field 'slop_deg_s'; did you mean 'slope_deg_s'?",
        ],
    ),
    (
        HEAD + "steps:\n  - kind: wait_for_contact\n    finger: bth\n    timeout_s: 5\n",
        [
            (
                "p.yaml:5:13: steps[0] (wait_for_contact): finger 'bth' is not one of F1, F2, "
                "both; did you mean 'both'?"
            )
        ],
    ),
    (
        HEAD + "steps:\n  - kind: hold\n    mu: ${muu}\n",
        ["p.yaml:5:9: unknown parameter '${muu}'; did you mean 'mu'?"],
    ),
    (
        HEAD + "sweep: {grid: {muu: [1, 2]}}\n" + RAMP,
        ["p.yaml:3:16: sweep.grid: 'muu' is not a declared parameter; did you mean 'mu'?"],
    ),
    (
        HEAD + "sweep: {grid: {nu: [1, 2]}}\n" + RAMP,
        ["p.yaml:3:16: sweep.grid: 'nu' is not a declared parameter; declare it under parameters:"],
    ),
    (
        HEAD + RAMP + "measures:\n  m: {signal: Fy, reduce: max}\n",
        ["p.yaml:8:15: measures.m: unknown signal 'Fy'; did you mean 'Fy_N'?"],
    ),
    (
        HEAD + RAMP + "measures:\n  m: {signal: Fy_N, reduce: max, from: {step: rmp}}\n",
        ["p.yaml:8:47: measures.m.from: no step with id or kind 'rmp'; did you mean 'ramp'?"],
    ),
    (
        HEAD + RAMP + "measures:\n  m: {signal: Fy_N, reduce: percentile}\n",
        ["p.yaml:8:6: measures.m: reduce: percentile needs q (0..100)"],
    ),
    (
        HEAD + "steps:\n  - kind: wait\n    duration_s: .nan\n",
        ["p.yaml:5:17: steps[0] (wait): duration_s = nan is not a finite number"],
    ),
    (
        HEAD + "bogus: 1\n" + RAMP,
        [
            (
                "p.yaml:3:1: protocol: unknown field 'bogus'; "
                "allowed: name, description, parameters, "
                "sweep, vary, object, fingers, controller, measures, on_failure, limits, "
                "expect, check, steps"
            )
        ],
    ),
    (
        "name: p\nsteps:\n  - !!python/object/apply:os.system [echo]\n",
        [
            (
                "p.yaml:3:5: YAML tag '!!python/object/apply:os.system' is not allowed: "
                "protocols are data, not code"
            )
        ],
    ),
]


@pytest.mark.parametrize(("text", "expected"), CASES)
def test_broken_snippets_give_exact_located_messages(text: str, expected: list[str]) -> None:
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(text, "p.yaml")
    assert [str(p) for p in info.value.problems] == expected


def test_every_problem_is_reported_at_once_in_file_order() -> None:
    text = (
        HEAD
        + "sweep: {grid: {nu: [1]}}\nsteps:\n  - kind: rmap\n  - kind: wait\n    duration_s: -1\n"
    )
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(text, "p.yaml")
    lines = [p.line for p in info.value.problems]
    assert len(lines) == 3 and lines == sorted(lines)


def test_a_sweep_value_out_of_range_names_the_point() -> None:
    text = HEAD + "sweep: {grid: {mu: [1, 50]}}\nsteps:\n  - kind: hold\n    mu: ${mu}\n"
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(text, "p.yaml")
    assert [str(p) for p in info.value.problems] == [
        "p.yaml:6:9: steps[0] (hold): mu = 50 exceeds the limit of 10 (at mu = 50)"
    ]


def test_parameters_are_substituted_with_their_types() -> None:
    text = (
        "name: p\nparameters: {slope: 2.5, f: F2}\nsteps:\n  - kind: ramp\n    finger: ${f}\n"
        "    slope_deg_s: ${slope}\n"
    )
    step = load_protocol_text(text).model.steps[0]
    assert (step.finger, step.slope_deg_s) == ("F2", 2.5)
    assert load_protocol_text(text, overrides={"slope": 7}).model.steps[0].slope_deg_s == 7


def test_sweep_grid_is_a_cartesian_product_with_repeats_point_major() -> None:
    text = (
        "name: p\nparameters: {a: 0, b: 0}\nsweep:\n  grid: {a: [1, 2], b: {start: 0, stop: 0.2,"
        " step: 0.1}}\n  repeats: 2\n" + RAMP
    )
    loaded = load_protocol_text(text)
    trials = list(loaded.trials())
    assert loaded.n_trials == len(trials) == 12
    assert [t.values for t in trials[:3]] == [
        {"a": 1, "b": 0.0},
        {"a": 1, "b": 0.0},
        {"a": 1, "b": 0.1},
    ]
    assert [t.repeat for t in trials[:4]] == [0, 1, 0, 1]
    assert trials[-1].values == {"a": 2, "b": 0.2}


def test_an_override_of_a_swept_parameter_pins_it() -> None:
    text = HEAD + "sweep: {grid: {mu: [0, 1, 2]}, repeats: 3}\n" + RAMP
    loaded = load_protocol_text(text, overrides={"mu": 4})
    assert loaded.n_trials == 3 and all(t.values == {"mu": 4} for t in loaded.trials())
    assert loaded.swept_names == ["mu"] and loaded.grid == {}
    assert loaded.parameters["mu"] == 4


def test_resolved_yaml_keeps_swept_references_and_substitutes_the_rest() -> None:
    text = (
        "name: p\nparameters: {mu: 0, s: 2}\nsweep: {grid: {mu: [0, 1]}, repeats: 2}\n"
        "steps:\n  - kind: ramp\n    finger: F1\n    slope_deg_s: ${s}\n"
        "  - kind: wait_for_contact\n    finger: F1\n    timeout_s: 9\n    then_mu: ${mu}\n"
    )
    resolved = load_protocol_text(text, overrides={"s": 3}).resolved_yaml()
    again = load_protocol_text(resolved)
    assert again.parameters == {"mu": 0, "s": 3} and again.n_trials == 4
    assert again.model.steps[0].slope_deg_s == 3
    assert [again.resolve(t.values).steps[1].then_mu for t in again.trials()] == [0, 0, 1, 1]
    assert "${mu}" in resolved and "${s}" not in resolved


def test_unknown_override_and_bad_syntax_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="unknown parameter 'muu'; did you mean 'mu'"):
        load_protocol_text(HEAD + RAMP, overrides={"muu": 1})
    with pytest.raises(ConfigError, match="expected NAME=VALUE"):
        parse_overrides(["mu"])
    assert parse_overrides(["mu=3", "name=abc", "x=0.5"]) == {"mu": 3, "name": "abc", "x": 0.5}


def test_a_million_trials_is_refused_before_anything_runs() -> None:
    text = HEAD + "sweep: {grid: {mu: {start: 0, stop: 10, step: 0.0001}}, repeats: 100}\n" + RAMP
    with pytest.raises(ValidationFailed, match="trials exceed the limit of 100000 trials"):
        load_protocol_text(text, "p.yaml")


def test_missing_file_is_a_config_error(tmp_path) -> None:
    with pytest.raises(ConfigError, match="no such protocol file"):
        load_protocol(tmp_path / "nope.yaml")
