"""``sweep.zip`` and ``sweep.points`` (issue 15): equal-length lists varied together and an
explicit list of points, crossed with the grid; their mistakes are located problems, and every
combined point (never a product of the names' values) is validated and limit-checked."""

from __future__ import annotations

import random
import re

import pytest
import yaml

from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.preflight.limit_gate import limit_problems
from softgrip_lab.preflight.trial_gate import trial_problems
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.protocol.sweep_space import Block, SweepSpace
from softgrip_lab.rig.rigfile import RigFile

BASE = """\
name: p
parameters: {a: 1, b: 2, c: 3, d: 4, status: 0}
sweep:
SWEEP
steps:
  - {kind: wait, duration_s: "${a}"}
measures:
  m: {signal: Fy_N, reduce: max}
"""


def _text(sweep: str) -> str:
    return BASE.replace("SWEEP", sweep)


def _problems(text: str, **overrides: object) -> list[str]:
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(text, "p.yaml", overrides)
    return [str(p) for p in info.value.problems]


ONE_PLACE = "sweep a parameter in one place only (grid, zip or points)"


@pytest.mark.parametrize(
    ("sweep", "expected"),
    [
        (
            "  zip: {a: [1, 2, 3], b: [1, 2]}",
            "p.yaml:4:26: sweep.zip.b: 2 value(s), but sweep.zip.a has 3; zipped lists need "
            "one value per point, the same number each",
        ),
        (
            "  zip: {a: [1, 2], bb: [1, 2]}",
            "p.yaml:4:20: sweep.zip: 'bb' is not a declared parameter; did you mean 'b'?",
        ),
        ("  zip: {a: [], b: [1]}", "p.yaml:4:12: sweep.zip.a: the list of values is empty"),
        (
            "  grid: {a: [1, 2]}\n  zip: {a: [1, 2], b: [3, 4]}",
            f"p.yaml:5:9: sweep.zip: 'a' is also swept by sweep.grid; {ONE_PLACE}",
        ),
        (
            "  zip: {a: [1, 2]}\n  points:\n    - {a: 1, b: 2}\n    - {a: 2, b: 3}",
            f"p.yaml:6:8: sweep.points[0]: 'a' is also swept by sweep.zip; {ONE_PLACE}",
        ),
        (
            "  points:\n    - {a: 1, cc: 2}\n    - {a: 2, cc: 3}",
            "p.yaml:5:14: sweep.points[0]: 'cc' is not a declared parameter; did you mean 'c'?",
        ),
        ("  points: []", "p.yaml:4:11: sweep.points: the list of points is empty"),
        ("  points: [{}, {}]", "p.yaml:4:11: sweep.points: the points set no parameter"),
        (
            "  zip: {status: [1, 2]}",
            "p.yaml:4:9: sweep.zip: 'status' is a column summary.csv has of its own "
            "(trial, repeat, status, reason); rename the parameter",
        ),
        (
            "  points:\n    - {a: 1, status: 1}\n    - {a: 2, status: 0}",
            "p.yaml:5:14: sweep.points[0]: 'status' is a column summary.csv has of its own "
            "(trial, repeat, status, reason); rename the parameter",
        ),
        ("  zip: {a: 3}", "p.yaml:4:12: sweep.zip: a = 3 is not a list"),
        ("  points: [1]", "p.yaml:4:12: sweep.points[0]: 1 is not a mapping"),
        (
            "  zip: {a: [1, -2]}",
            "p.yaml:6:30: steps[0] (wait): duration_s = -2 must be above 0 s (at a = -2)",
        ),
        (
            "  points:\n    - {a: 1}\n    - {a: -1}",
            "p.yaml:8:30: steps[0] (wait): duration_s = -1 must be above 0 s (at a = -1)",
        ),
    ],
)
def test_a_zip_or_points_mistake_is_located(sweep: str, expected: str) -> None:
    assert _problems(_text(sweep)) == [expected]


def test_a_point_missing_a_parameter_another_sets_is_located_at_the_point() -> None:
    text = _text("  points:\n    - {a: 1, b: 2}\n    - {a: 2}\n    - {b: 3, c: 1}")
    tail = "; every point must set the same parameters"
    assert _problems(text) == [
        "p.yaml:5:7: sweep.points[0]: no value for 'c' (sweep.points[2] sets it)" + tail,
        "p.yaml:6:7: sweep.points[1]: no value for 'b' (sweep.points[0] sets it), "
        "'c' (sweep.points[2] sets it)" + tail,
        "p.yaml:7:7: sweep.points[2]: no value for 'a' (sweep.points[0] sets it)" + tail,
    ]


def test_a_measure_named_like_a_zipped_or_listed_parameter_is_refused() -> None:
    text = _text("  zip: {b: [1, 2]}\n  points: [{c: 1}]").replace("  m: {", "  c: {")
    assert _problems(text) == [
        "p.yaml:9:3: measures: 'c' is also a swept parameter; summary.csv needs one column per name"
    ]


def test_the_trial_count_multiplies_grid_zip_and_points() -> None:
    text = _text(
        "  grid: {b: {start: 0, stop: 999, step: 1}}\n  zip: {c: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]}"
        "\n  points: [{d: 1}, {d: 2}, {d: 3}, {d: 4}, {d: 5}, {d: 6}, {d: 7}, {d: 8}, {d: 9}, "
        "{d: 10}, {d: 11}]"
    )
    assert _problems(text) == [
        "p.yaml:4:3: sweep: 1000 values of b x 10 zipped values of c x 11 listed points x 1 "
        "repeat(s) = 110000 trials exceed the limit of 100000 trials"
    ]
    loaded = load_protocol_text(text.replace("stop: 999", "stop: 99"), "p.yaml")
    assert loaded.n_trials == 100 * 10 * 11 == len(loaded.points())


COMBINED = _text(
    "  grid: {d: [10, 20]}\n  zip: {a: [1, 2, 3], b: [4, 5, 6]}\n"
    "  points:\n    - {c: 7}\n    - {c: 8}\n  repeats: 2"
)


def test_points_are_grid_outer_then_zip_then_points_inner() -> None:
    loaded = load_protocol_text(COMBINED, "p.yaml")
    assert loaded.swept_names == ["d", "a", "b", "c"]
    assert loaded.n_trials == 2 * 3 * 2 * 2
    expected = [
        {"d": d, "a": a, "b": b, "c": c}
        for d in (10, 20)
        for a, b in ((1, 4), (2, 5), (3, 6))
        for c in (7, 8)
    ]
    assert loaded.points() == expected
    trials = list(loaded.trials())
    assert [(t.index, t.point, t.repeat) for t in trials[:4]] == [
        (0, 0, 0),
        (1, 0, 1),
        (2, 1, 0),
        (3, 1, 1),
    ]
    assert [t.values for t in trials[::2]] == expected


def test_a_grid_only_sweep_keeps_its_order() -> None:
    text = _text("  grid: {a: [1, 2], b: [3, 4, 5]}")
    loaded = load_protocol_text(text, "p.yaml")
    assert loaded.points() == [{"a": a, "b": b} for a in (1, 2) for b in (3, 4, 5)]
    assert loaded.space == SweepSpace.of_grid({"a": [1, 2], "b": [3, 4, 5]})


def test_zipped_values_are_not_crossed_by_the_checks() -> None:
    # a + b is 5 at every point; crossing a and b (1 with 6) would give a wait of -5 s
    text = _text("  zip: {a: [1, 2, 3], b: [4, 3, 2]}").replace(
        '  - {kind: wait, duration_s: "${a}"}',
        '  - {kind: wait, duration_s: "${a}"}\n  - {kind: prompt, message: "${a} ${b}"}',
    )
    loaded = load_protocol_text(text, "p.yaml")
    assert [c for c, _ in loaded.variants(("steps", 1))] == [
        {"a": 1, "b": 4},
        {"a": 2, "b": 3},
        {"a": 3, "b": 2},
    ]


def test_a_limit_is_checked_at_every_combined_point_and_names_it() -> None:
    text = """\
name: p
parameters: {v: 10, lim: 60}
sweep:
  zip: {v: [10, 50, 40], lim: [20, 60, 30]}
limits: {max_arm_speed_mm_s: "${lim}"}
object: {radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: arm}
steps:
  - {kind: pull, axis: -Y, speed_mm_s: "${v}", distance_mm: 10}
"""
    # crossed, v = 50 with lim = 20 would be refused too; zipped, only the third point is over
    loaded = load_protocol_text(text, "p.yaml")
    assert [str(p) for p in limit_problems(loaded, RigFile(), "rig.yaml")] == [
        "p.yaml:8:40: steps[0] (pull): speed_mm_s = 40 exceeds the limit of 30 mm/s "
        "(limits.max_arm_speed_mm_s) (at v = 40, lim = 30)"
    ]
    fine = text.replace("lim: [20, 60, 30]", "lim: [20, 60, 40]")
    assert limit_problems(load_protocol_text(fine, "p.yaml"), RigFile(), "rig.yaml") == []


def test_the_trial_gate_sees_the_listed_points_only() -> None:
    # two pulls of 60 mm each; crossing the distances (60 + 60) would exceed the 100 mm travel
    text = """\
name: p
parameters: {d1: 10, d2: 10}
sweep:
  points:
    - {d1: 60, d2: 10}
    - {d1: 10, d2: 60}
limits: {max_arm_travel_mm: 100}
object: {radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: arm}
steps:
  - {kind: pull, axis: -Y, speed_mm_s: 10, distance_mm: "${d1}"}
  - {kind: pull, axis: -Y, speed_mm_s: 10, distance_mm: "${d2}"}
"""
    loaded = load_protocol_text(text, "p.yaml")
    assert trial_problems(loaded, RigFile().limits) == []
    crossed = text.replace("{d1: 10, d2: 60}", "{d1: 60, d2: 60}")
    (problem,) = trial_problems(load_protocol_text(crossed, "p.yaml"), RigFile().limits)
    assert "(at d1 = 60, d2 = 60)" in str(problem) and "100 mm" in str(problem)


def test_set_pins_a_zipped_parameter_at_every_point() -> None:
    loaded = load_protocol_text(COMBINED, "p.yaml", {"a": 9})
    assert loaded.n_trials == 2 * 3 * 2 * 2  # the zip's rows stay
    assert loaded.swept_names == ["d", "a", "b", "c"]
    assert [p["a"] for p in loaded.points()] == [9] * 12
    assert [p["b"] for p in loaded.points()][:6] == [4, 4, 5, 5, 6, 6]
    whole = load_protocol_text(COMBINED, "p.yaml", {"a": 9, "b": 0, "c": 1})
    assert whole.n_trials == 2 * 2 and whole.points()[0] == {"d": 10, "a": 9, "b": 0, "c": 1}


def test_protocol_yaml_keeps_zip_and_points_and_loads_again() -> None:
    loaded = load_protocol_text(COMBINED, "p.yaml")
    data = yaml.safe_load(loaded.resolved_yaml())
    assert data["sweep"] == {
        "grid": {"d": [10, 20]},
        "zip": {"a": [1, 2, 3], "b": [4, 5, 6]},
        "points": [{"c": 7}, {"c": 8}],
        "repeats": 2,
    }
    again = load_protocol_text(loaded.resolved_yaml(), "protocol.yaml")
    assert again.points() == loaded.points() and again.n_trials == loaded.n_trials


def test_a_grid_only_protocol_yaml_has_no_zip_or_points() -> None:
    loaded = load_protocol_text(_text("  grid: {a: [1, 2]}"), "p.yaml")
    assert yaml.safe_load(loaded.resolved_yaml())["sweep"] == {"grid": {"a": [1, 2]}, "repeats": 1}


def test_combos_project_the_real_points() -> None:
    space = SweepSpace(
        (
            Block("grid", ("g",), ((0,), (1,))),
            Block("zip", ("a", "b"), ((1, 4), (1, 5), (2, 5))),
        )
    )
    assert list(space.combos(["a"])) == [{"a": 1}, {"a": 2}]
    assert list(space.combos(["b", "g"])) == [
        {"b": 4, "g": 0},
        {"b": 5, "g": 0},
        {"b": 4, "g": 1},
        {"b": 5, "g": 1},
    ]
    assert list(space.combos([])) == [{}]
    assert len(space) == 6 and space.columns["a"] == [1, 1, 2]


FORMS = {  # field text -> its value at a point
    "${a}": lambda p: p["a"],
    "${b}0": lambda p: 10 * p["b"],
    "${a}${b}": lambda p: 10 * p["a"] + p["b"],
    "${c}${d}": lambda p: 10 * p["c"] + p["d"],
    "${d}0": lambda p: 10 * p["d"],
    "45": lambda p: 45,
}


def _random_sweep(rng: random.Random) -> str:
    """a and b zipped, c on the grid, d listed (or a, b, d listed and c zipped)."""
    n = rng.randint(1, 5)
    a, b = ([rng.randint(1, 9) for _ in range(n)] for _ in range(2))
    c = sorted({rng.randint(1, 9) for _ in range(3)})
    d = [rng.randint(1, 9) for _ in range(rng.randint(1, 4))]
    if rng.random() < 0.5:
        return f"  grid: {{c: {c}}}\n  zip: {{a: {a}, b: {b}}}\n  points: " + str(
            [{"d": v} for v in d]
        ).replace("'", "")
    points = [{"a": x, "b": y, "d": rng.choice(d)} for x, y in zip(a, b)]
    return f"  zip: {{c: {c}}}\n  points: " + str(points).replace("'", "")


def test_the_limit_gate_agrees_with_brute_force_over_every_combined_point() -> None:
    rng = random.Random(15)
    refused = 0
    for _ in range(60):
        speed, limit = rng.choice(list(FORMS)), rng.choice(list(FORMS))
        text = (
            "name: p\nparameters: {a: 1, b: 1, c: 1, d: 1}\nsweep:\n"
            + _random_sweep(rng)
            + f"\nlimits: {{max_arm_speed_mm_s: '{limit}'}}\n"
            "object: {radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: arm}\nsteps:\n"
            f"  - {{kind: pull, axis: -Y, speed_mm_s: '{speed}', distance_mm: 10}}\n"
        )
        loaded = load_protocol_text(text, "p.yaml")
        over = [p for p in loaded.points() if FORMS[speed](p) > FORMS[limit](p)]
        problems = [str(p) for p in limit_problems(loaded, RigFile(), "rig.yaml")]
        assert bool(problems) == bool(over), (text, problems, over)
        if problems:  # the pair it names is one a point really has
            value, bound = re.search(
                r"= (\S+) exceeds the limit of (\S+) mm/s", problems[0]
            ).groups()
            pairs = {(FORMS[speed](p), FORMS[limit](p)) for p in over}
            assert (float(value), float(bound)) in {(float(v), float(w)) for v, w in pairs}
            refused += 1
    assert 10 < refused < 50  # both outcomes are exercised
