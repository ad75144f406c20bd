"""Every sweep point is validated (schema and limits) before anything moves, however large the
sweep; sweeps are counted before they are built; nonsense is refused, located (issue 13)."""

from __future__ import annotations

import pytest

from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.preflight.limit_gate import limit_problems
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile

PULL = """\
name: sweep
parameters: {v: 10, k: 0}
sweep:
  grid:
    v: [10, 50]
    k: {start: 0, stop: 1999, step: 1}
limits: {max_arm_speed_mm_s: 30}
object: {radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: arm}
steps:
  - {kind: prompt, message: "point ${k}"}
  - {kind: pull, axis: -Y, speed_mm_s: "${v}", distance_mm: 10}
"""


def _problems(text: str, **overrides) -> list[str]:
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(text, "p.yaml", overrides)
    return [str(p) for p in info.value.problems]


def test_a_limit_beyond_point_2000_is_found() -> None:
    # points 0..1999 pull at 10 mm/s, points 2000..3999 at 50: the old check stopped at 2,000
    loaded = load_protocol_text(PULL, "p.yaml")
    assert loaded.n_trials == 4000
    problems = [str(p) for p in limit_problems(loaded, RigFile(), "rig.yaml")]
    assert problems == [
        "p.yaml:11:40: steps[1] (pull): speed_mm_s = 50 exceeds the limit of "
        "30 mm/s (limits.max_arm_speed_mm_s) (at v = 50)"
    ]


def test_a_swept_limit_is_compared_point_by_point() -> None:
    # the limit follows the sweep: v = 50 with a 60 mm/s limit is fine, v = 40 with 30 is not
    text = PULL.replace(
        "limits: {max_arm_speed_mm_s: 30}", "limits: {max_arm_speed_mm_s: '${lim}'}"
    )
    text = text.replace("v: [10, 50]", "v: [40, 50]\n    lim: [30, 60]").replace(
        "{v: 10, k: 0}", "{v: 10, k: 0, lim: 60}"
    )
    problems = [
        str(p) for p in limit_problems(load_protocol_text(text, "p.yaml"), RigFile(), "rig.yaml")
    ]
    assert problems == [
        "p.yaml:12:40: steps[1] (pull): speed_mm_s = 50 exceeds the limit of "
        "30 mm/s (limits.max_arm_speed_mm_s) (at v = 50, lim = 30)"
    ]
    tied = text.replace('speed_mm_s: "${v}"', 'speed_mm_s: "${lim}"')
    assert limit_problems(load_protocol_text(tied, "p.yaml"), RigFile(), "rig.yaml") == []


def test_a_bad_value_only_from_point_2000_is_found() -> None:
    text = PULL.replace("v: [10, 50]", "d: [1, -5]").replace("{v: 10, k: 0}", "{v: 10, k: 0, d: 1}")
    text = (
        text.replace('speed_mm_s: "${v}"', "speed_mm_s: 20")
        + "  - {kind: wait, duration_s: '${d}'}\n"
    )
    assert _problems(text) == [
        "p.yaml:12:30: steps[2] (wait): duration_s = -5 must be above 0 s (at d = -5)"
    ]


def test_one_hundred_thousand_points_are_all_checked() -> None:
    text = """\
name: big
parameters: {d: 1, k: 0}
sweep:
  grid:
    d: [1, 2, -5]
    k: {start: 0, stop: 33332, step: 1}
steps:
  - {kind: prompt, message: "point ${k}"}
  - {kind: wait, duration_s: "${d}"}
"""
    assert _problems(text) == [
        "p.yaml:9:30: steps[1] (wait): duration_s = -5 must be above 0 s (at d = -5)"
    ]
    loaded = load_protocol_text(text.replace("-5]", "3]"), "p.yaml")
    assert loaded.n_trials == 99_999


def test_many_failing_values_are_counted_not_listed() -> None:
    text = (
        PULL.replace('speed_mm_s: "${v}"', "speed_mm_s: 20").replace(
            'message: "point ${k}"', "message: point"
        )
        + "  - {kind: wait, duration_s: '${k}'}\n"
    )
    text = text.replace("start: 0, stop: 1999", "start: -1000, stop: 999").replace("k: 0}", "k: 1}")
    assert _problems(text) == [
        "p.yaml:12:30: steps[2] (wait): duration_s = -1000.0 must be above 0 s (at k = -1000; and "
        "at 1000 more value(s) of k)"
    ]


@pytest.mark.parametrize(
    ("grid", "message"),
    [
        (
            "{start: 0, stop: 1.0e308, step: 1}",
            "the range 0..1e+308 in steps of 1 has too many "
            "values to count; the limit is 100000 trials",
        ),
        (
            "{start: 0, stop: 1, step: 1e-320}",
            "the range 0..1 in steps of 9.99989e-321 has too many "
            "values to count; the limit is 100000 trials",
        ),
        ("{start: 0, stop: 1.0e9, step: 1}", None),
        ("{start: 0, stop: 1.0e7, step: 1}", None),
    ],
)
def test_huge_sweeps_are_counted_before_they_are_built(grid: str, message: str | None) -> None:
    text = (
        f"name: p\nparameters: {{x: 0}}\nsweep: {{grid: {{x: {grid}}}}}\nsteps:\n"
        "  - {kind: wait, duration_s: 1}\n"
    )
    (problem,) = _problems(text)
    if message is None:
        n = int(float(grid.split("stop: ")[1].split(",")[0])) + 1
        assert problem == (
            f"p.yaml:3:8: sweep: {n} values of x x 1 repeat(s) = {n} trials "
            "exceed the limit of 100000 trials"
        )
    else:
        assert problem == f"p.yaml:3:19: sweep.grid.x: {message}"


def test_a_sweep_with_no_points_is_refused() -> None:
    text = (
        "name: p\nparameters: {x: 0}\nsweep: {grid: {x: {start: 5, stop: 1, step: 1}}}\n"
        "steps:\n  - {kind: wait, duration_s: 1}\n"
    )
    assert _problems(text) == [
        "p.yaml:3:19: sweep.grid.x: the range 5..1 in steps of 1 has no "
        "values; stop = 1 must be at or above start = 5"
    ]


def test_a_step_finer_than_the_rounding_is_refused() -> None:
    text = (
        "name: p\nparameters: {x: 0}\nsweep: {grid: {x: {start: 0, stop: 1.0e-11, "
        "step: 1.0e-13}}}\nsteps:\n  - {kind: wait, duration_s: 1}\n"
    )
    assert _problems(text) == [
        "p.yaml:3:51: sweep.grid.x: step = 1e-13 is finer than the 1e-12 "
        "resolution of sweep values (they are rounded to 12 decimals)"
    ]


@pytest.mark.parametrize(
    ("name", "why"),
    [
        ("trial", "is a column summary.csv has of its own (trial, repeat, status, reason)"),
        ("repeat", "is a column summary.csv has of its own (trial, repeat, status, reason)"),
        ("status", "is a column summary.csv has of its own (trial, repeat, status, reason)"),
        ("reason", "is a column summary.csv has of its own (trial, repeat, status, reason)"),
        ("''", "needs a name, not ''"),
        ("mu", "is also a swept parameter"),
    ],
)
def test_a_measure_named_like_another_column_is_refused(name: str, why: str) -> None:
    text = (
        "name: p\nparameters: {mu: 0}\nsweep: {grid: {mu: [0, 1]}}\nsteps:\n"
        f"  - {{kind: wait, duration_s: 1}}\nmeasures:\n  {name}: {{signal: Fy_N, reduce: max}}\n"
    )
    shown = name.strip("'")
    assert _problems(text) == [
        f"p.yaml:7:3: measures: '{shown}' {why}; summary.csv needs one column per name"
    ]


def test_a_swept_parameter_named_like_a_summary_column_is_refused() -> None:
    text = (
        "name: p\nparameters: {status: 0}\nsweep: {grid: {status: [0, 1]}}\nsteps:\n"
        "  - {kind: wait, duration_s: 1}\n"
    )
    assert _problems(text) == [
        "p.yaml:3:16: sweep.grid: 'status' is a column summary.csv has of "
        "its own (trial, repeat, status, reason); rename the parameter"
    ]


GRASP = """\
name: p
parameters: {mu: 1}
object: {radius_mm: 20, x_mm: 0, y_mm: 150}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 4}
  - {kind: wait_for_contact, finger: F1, timeout_s: 20}
  - {kind: hold, mu: "${mu}"}
"""


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        (
            "radius_mm: 20",
            "radius_mm: true",
            "p.yaml:3:21: object: radius_mm = true is not a number "
            "(a boolean is never read as 1 or 0)",
        ),
        (
            "name: p",
            "name: p\nsweep: {repeats: true}",
            "p.yaml:2:18: sweep: repeats = true is not a number "
            "(a boolean is never read as 1 or 0)",
        ),
        (
            "slope_deg_s: 4",
            "slope_deg_s: false",
            "p.yaml:5:43: steps[0] (ramp): slope_deg_s = false is not a number (a boolean is never "
            "read as 1 or 0)",
        ),
    ],
)
def test_booleans_are_not_numbers(old: str, new: str, expected: str) -> None:
    assert expected in _problems(GRASP.replace(old, new))


def test_a_boolean_override_is_not_a_number() -> None:
    assert _problems(GRASP, mu=True) == [
        "p.yaml:7:22: steps[2] (hold): mu = true is not a number (a boolean is never read as 1 "
        "or 0)"
    ]


def test_a_swept_boolean_is_not_a_number() -> None:
    text = GRASP + "sweep: {grid: {mu: [1, true]}}\n"
    assert _problems(text) == [
        "p.yaml:7:22: steps[2] (hold): mu = true is not a number (a boolean is never read as 1 "
        "or 0) (at mu = true)"
    ]


def test_booleans_stay_booleans_and_text_numbers_stay_numbers() -> None:
    text = GRASP.replace("radius_mm: 20", "radius_mm: 2e1").replace(
        "slope_deg_s: 4}", "slope_deg_s: 4, detect_contact: false}"
    )
    loaded = load_protocol_text(text, "p.yaml")
    assert loaded.model.object.radius_mm == 20.0
    assert loaded.model.steps[0].detect_contact is False


def test_a_limit_on_quoted_sweep_values_is_found() -> None:
    text = PULL.replace("v: [10, 50]", "v: ['10', '5.0e1']")
    problems = [
        str(p) for p in limit_problems(load_protocol_text(text, "p.yaml"), RigFile(), "rig.yaml")
    ]
    assert problems == [
        "p.yaml:11:40: steps[1] (pull): speed_mm_s = 50 exceeds the limit of "
        "30 mm/s (limits.max_arm_speed_mm_s) (at v = 5.0e1)"
    ]


def test_an_empty_list_beside_an_uncountable_range_is_one_problem() -> None:
    text = (
        "name: p\nparameters: {x: 0, y: 0}\nsweep: {grid: {x: {start: 0, stop: 1.0e308, "
        "step: 1}, y: []}}\nsteps:\n  - {kind: wait, duration_s: 1}\n"
    )
    assert _problems(text) == ["p.yaml:3:58: sweep.grid.y: the list of values is empty"]


def test_a_5000_digit_override_is_refused_in_one_line() -> None:
    from softgrip_lab.core.errors import ConfigError
    from softgrip_lab.protocol.loader import parse_overrides

    with pytest.raises(
        ConfigError,
        match=r"^--set mu: the value is 5000 characters long; the "
        r"limit is 200 characters$",
    ):
        parse_overrides(["mu=" + "9" * 5000])
