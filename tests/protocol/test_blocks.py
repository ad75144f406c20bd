"""``repeat:`` blocks: written out at load time into flat steps, with located problems
(issue 15, section 1)."""

from __future__ import annotations

import pytest

from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.protocol.loader import load_protocol_text


def _load(text: str):
    return load_protocol_text(text, "p.yaml")


def _problems(text: str) -> list[str]:
    with pytest.raises(ValidationFailed) as info:
        _load(text)
    return [str(p) for p in info.value.problems]


CYCLES = """\
name: p
parameters: {hold_s: 2}
steps:
  - {kind: prompt, message: start}
  - repeat:
      times: 3
      steps:
        - {kind: ramp, id: grasp, finger: both, slope_deg_s: 20}
        - {kind: wait, id: hold, duration_s: '${hold_s + cycle}'}
        - {kind: wait, duration_s: '${cycle + 1}'}
        - {kind: release, finger: both}
  - {kind: wait, id: last, duration_s: 1}
"""


def _steps(text: str) -> list:
    return list(_load(text).resolve().steps)  # type: ignore[attr-defined]


def test_a_block_is_written_out_times_times_with_ids_and_cycle():
    steps = _steps(CYCLES)
    assert [s.kind for s in steps] == ["prompt"] + ["ramp", "wait", "wait", "release"] * 3 + [
        "wait"
    ]
    assert [s.id for s in steps if s.kind == "ramp"] == ["grasp.0", "grasp.1", "grasp.2"]
    holds = [s for s in steps if s.id and s.id.startswith("hold")]
    assert [(s.id, s.duration_s) for s in holds] == [("hold.0", 2), ("hold.1", 3), ("hold.2", 4)]
    assert [s.duration_s for s in steps if s.kind == "wait" and s.id is None] == [1, 2, 3]
    assert steps[-1].id == "last"  # a step outside a block keeps its id
    assert [s.event_tags() for s in steps[:3]] == [{}, {"cycle": 0}, {"cycle": 0}]
    assert steps[-2].event_tags() == {"cycle": 2}


def test_a_whole_cycle_reference_is_the_integer():
    text = CYCLES.replace(
        "{kind: wait, duration_s: '${cycle + 1}'}", "{kind: prompt, message: '${cycle}'}"
    )
    with pytest.raises(ValidationFailed) as info:  # a prompt's message is a string, not 0
        _load(text)
    assert "message" in str(info.value.problems[0])
    text = CYCLES.replace(
        "{kind: wait, duration_s: '${cycle + 1}'}", "{kind: prompt, message: 'cycle ${cycle} of 3'}"
    )
    messages = [s.message for s in _steps(text) if s.kind == "prompt"][1:]
    assert messages == ["cycle 0 of 3", "cycle 1 of 3", "cycle 2 of 3"]


NESTED = """\
name: p
steps:
  - repeat:
      times: 2
      steps:
        - {kind: wait, id: outer, duration_s: '${cycle + 1}'}
        - repeat:
            times: 2
            steps:
              - {kind: wait, id: grasp, duration_s: '${10 + cycle}'}
measures:
  m: {signal: F_N, reduce: max, from: {step: grasp.1, cycle: 0}, to: {step: outer, cycle: 1}}
"""


def test_nested_blocks_name_outer_cycle_first_and_bind_the_innermost_cycle():
    loaded = _load(NESTED)
    steps = list(loaded.resolve().steps)  # type: ignore[attr-defined]
    assert [(s.id, s.duration_s) for s in steps] == [
        ("outer.0", 1),
        ("grasp.0.0", 10),
        ("grasp.0.1", 11),
        ("outer.1", 2),
        ("grasp.1.0", 10),
        ("grasp.1.1", 11),
    ]
    assert steps[2].event_tags() == {"cycle": 1, "cycles": [0, 1]}
    assert steps[3].event_tags() == {"cycle": 1}


def test_the_run_protocol_yaml_is_the_flat_step_list():
    loaded = _load(CYCLES)
    flat = loaded.resolved_yaml()
    assert "repeat" not in flat and "id: grasp.2" in flat
    again = load_protocol_text(flat, "protocol.yaml")
    assert [s.id for s in again.resolve().steps] == [s.id for s in loaded.resolve().steps]  # type: ignore[attr-defined]


def test_a_protocol_without_blocks_keeps_its_document():
    text = "name: p\nsteps:\n  - {kind: wait, duration_s: 1}\n"
    loaded = _load(text)
    assert loaded.doc.origins == {}
    assert loaded.doc.data["steps"] == [{"kind": "wait", "duration_s": 1}]


@pytest.mark.parametrize(
    ("block", "expected"),
    [
        (
            "{times: 0, steps: [{kind: wait, duration_s: 1}]}",
            "p.yaml:3:21: steps[0].repeat.times = 0 must be from 1 to 1000 cycles",
        ),
        (
            "{times: 2.5, steps: [{kind: wait, duration_s: 1}]}",
            "p.yaml:3:21: steps[0].repeat.times = 2.5 must be a whole number",
        ),
        (
            "{times: true, steps: [{kind: wait, duration_s: 1}]}",
            "p.yaml:3:21: steps[0].repeat.times = true must be a whole number",
        ),
        (
            "{times: '${n}', steps: [{kind: wait, duration_s: 1}]}",
            "p.yaml:3:21: steps[0].repeat.times: '${n}' must be a literal number; the number of "
            "cycles cannot be a parameter (the step list is fixed for a sweep)",
        ),
        (
            "{times: 2, steps: []}",
            "p.yaml:3:31: steps[0].repeat: steps is empty; a block needs at least one step",
        ),
        (
            "{times: 2}",
            "p.yaml:3:13: steps[0].repeat: steps is missing; a block needs at least one step",
        ),
        (
            "{steps: [{kind: wait, duration_s: 1}]}",
            "p.yaml:3:13: steps[0].repeat: times is missing; how many cycles to run",
        ),
        (
            "{times: 2, step: [{kind: wait, duration_s: 1}], steps: [{kind: wait, duration_s: 1}]}",
            "p.yaml:3:24: steps[0].repeat: unknown field 'step'; did you mean 'steps'?",
        ),
        ("[1, 2]", "p.yaml:3:13: steps[0]: repeat: needs a mapping {times: N, steps: [...]}"),
    ],
)
def test_a_bad_block_is_located(block, expected):
    text = f"name: p\nsteps:\n  - repeat: {block}\n"
    assert expected in _problems(text)


def test_keys_next_to_repeat_are_refused():
    block = "{repeat: {times: 2, steps: [{kind: wait, duration_s: 1}]}, when: 'x'}"
    text = f"name: p\nsteps:\n  - {block}\n"
    (problem,) = _problems(text)
    assert problem.startswith("p.yaml:3:64: steps[0]: unknown field 'when' next to repeat:")


def test_too_many_written_out_steps_are_refused():
    inner = "{repeat: {times: 100, steps: [{kind: wait, duration_s: 1}]}}"
    text = f"name: p\nsteps:\n  - repeat: {{times: 11, steps: [{inner}]}}\n"
    problems = _problems(text)
    assert (
        "p.yaml:3:3: steps: the repeat: blocks expand to 1001 steps; the limit is 1000 steps"
        in (problems)
    )


def test_a_step_problem_is_named_as_written_once_when_every_cycle_has_it():
    text = CYCLES.replace("slope_deg_s: 20", "slope_deg_s: 25")
    assert _problems(text) == [
        "p.yaml:8:62: steps[1].repeat.steps[0] (ramp): slope_deg_s = 25 exceeds the limit of "
        "20 deg/s"
    ]


def test_a_problem_of_one_cycle_names_the_cycle():
    text = CYCLES.replace("'${cycle + 1}'", "'${cycle - 1}'")
    assert _problems(text) == [
        "p.yaml:10:36: steps[1].repeat.steps[2] (wait, cycle 0): duration_s = -1.0 must be "
        "above 0 s",
        "p.yaml:10:36: steps[1].repeat.steps[2] (wait, cycle 1): duration_s = 0.0 must be "
        "above 0 s",
    ]


def test_a_step_after_a_block_is_named_by_its_place_in_the_file():
    text = CYCLES.replace("{kind: wait, id: last, duration_s: 1}", "{kind: wait, id: last}")
    (problem,) = _problems(text)
    assert problem.startswith("p.yaml:12:5: steps[2] (wait): ")


def test_cycle_outside_a_block_and_as_a_parameter_are_refused():
    text = "name: p\nsteps:\n  - {kind: wait, duration_s: '${cycle}'}\n"
    assert _problems(text) == [
        "p.yaml:3:30: unknown parameter '${cycle}'; ${cycle} exists only inside a repeat: block"
    ]
    text = CYCLES.replace("{hold_s: 2}", "{hold_s: 2, cycle: 1}")
    assert (
        "p.yaml:2:25: parameters.cycle: 'cycle' is reserved in a protocol with repeat: blocks "
        "(${cycle} is the block's cycle there); rename the parameter"
    ) in _problems(text)


WINDOW = CYCLES + "measures:\n  m: {signal: F_N, reduce: max, from: BOUND}\n"


@pytest.mark.parametrize(
    ("bound", "expected"),
    [
        (
            "{step: hold}",
            "p.yaml:14:46: measures.m.from: no step with id or kind 'hold'; it is in a repeat: "
            "block: name a cycle, e.g. {step: hold, cycle: 0}",
        ),
        (
            "{step: hold, cycle: 3}",
            "p.yaml:14:46: measures.m.from: no step with id or kind 'hold.3'; did you mean "
            "'hold.2'?",
        ),
        ("{t_s: 1, cycle: 1}", "p.yaml:14:55: measures.m.from: cycle is used only with step:"),
    ],
)
def test_a_window_names_a_cycle(bound, expected):
    assert expected in _problems(WINDOW.replace("BOUND", bound))


def test_a_window_on_a_cycle_validates():
    loaded = _load(WINDOW.replace("BOUND", "{step: hold, cycle: 2}"))
    bound = loaded.model.measures["m"].start  # type: ignore[union-attr]
    assert (bound.step, bound.cycle) == ("hold", 2)
