"""Tests of the safe YAML loader: plain data, positions, and located refusals."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.protocol import source
from softgrip_lab.protocol.source import MAX_BYTES, MAX_DEPTH, MAX_NODES, SourceDoc, load_yaml


def _load(text: str) -> SourceDoc:
    return load_yaml(textwrap.dedent(text), "p.yaml")


def _refusals(text: str) -> list[str]:
    with pytest.raises(ValidationFailed) as info:
        load_yaml(textwrap.dedent(text), "p.yaml")
    return [str(p) for p in info.value.problems]


# --- plain data ---------------------------------------------------------------------------


def test_scalars_become_plain_python_values() -> None:
    doc = _load(
        """\
        s: hello
        q: "007"
        i: 42
        x: 0x1f
        f: 2.5
        inf: .inf
        t: true
        n: null
        empty:
        date: 2024-05-01
        explicit: !!str 12
        """
    )
    assert doc.data == {
        "s": "hello",
        "q": "007",
        "i": 42,
        "x": 31,
        "f": 2.5,
        "inf": float("inf"),
        "t": True,
        "n": None,
        "empty": None,
        "date": "2024-05-01",  # dates stay text: pydantic parses date fields itself
        "explicit": "12",
    }
    assert type(doc.data["i"]) is int and type(doc.data["t"]) is bool


def test_nested_collections_and_aliases_build_independent_copies() -> None:
    doc = _load(
        """\
        base: &b {kind: ramp, slope: [1, 2]}
        steps:
          - *b
          - *b
        """
    )
    assert doc.data["steps"] == [{"kind": "ramp", "slope": [1, 2]}] * 2
    assert doc.data["steps"][0] is not doc.data["steps"][1]
    assert doc.path == "p.yaml" and doc.text.startswith("base:")


def test_merge_keys_fill_in_without_overriding_explicit_entries() -> None:
    doc = _load(
        """\
        defaults: &d {slope: 1, finger: F1}
        more: &m {finger: F2, hold: 3}
        step:
          <<: [*d, *m]
          slope: 5
        """
    )
    assert doc.data["step"] == {"slope": 5, "finger": "F1", "hold": 3}


# --- positions ----------------------------------------------------------------------------

_POSITIONS = """\
name: demo
object:
  radius_mm: 30
steps:
  - kind: ramp
    slope: 5
  - {kind: wait, duration_s: 2}
"""


@pytest.mark.parametrize(
    ("loc", "key", "expected"),
    [
        ((), False, (1, 1)),
        (("name",), False, (1, 7)),
        (("name",), True, (1, 1)),
        (("object",), False, (3, 3)),
        (("object", "radius_mm"), False, (3, 14)),
        (("object", "radius_mm"), True, (3, 3)),
        (("steps",), False, (5, 3)),
        (("steps", 0), False, (5, 5)),
        (("steps", 0, "slope"), False, (6, 12)),
        (("steps", 0, "slope"), True, (6, 5)),
        (("steps", 1), False, (7, 5)),
        (("steps", 1, "duration_s"), False, (7, 30)),
        (("steps", 1, "duration_s"), True, (7, 18)),
        # missing parts fall back to the deepest existing prefix: the enclosing mapping
        (("steps", 0, "finger"), False, (5, 5)),
        (("steps", 0, "finger"), True, (5, 5)),
        (("steps", 9, "slope"), False, (5, 3)),
        (("nothing", "here"), False, (1, 1)),
        (["steps", 1], False, (7, 5)),
    ],
)
def test_locate(loc: tuple, key: bool, expected: tuple[int, int]) -> None:
    assert load_yaml(_POSITIONS, "p.yaml").locate(loc, key=key) == expected


def test_alias_uses_point_at_the_alias_and_inner_values_at_the_anchor() -> None:
    doc = _load(
        """\
        steps:
          - &r {kind: ramp, slope: 5}
          - *r
        """
    )
    assert doc.locate(("steps", 1)) == (3, 5)
    assert doc.locate(("steps", 1, "slope")) == (2, 28)
    assert doc.locate(("steps", 1, "slope"), key=True) == (2, 21)


def test_problem_helper_locates_a_message() -> None:
    doc = load_yaml(_POSITIONS, "p.yaml")
    assert str(doc.problem(("object", "radius_mm"), "too big")) == "p.yaml:3:14: too big"


def test_comments_and_a_document_marker_do_not_shift_positions() -> None:
    doc = _load(
        """\
        # a protocol
        ---
        name: x   # trailing comment
        """
    )
    assert doc.locate(("name",)) == (3, 7)
    assert doc.locate((), key=True) == (3, 1)


# --- refusals -----------------------------------------------------------------------------

_REFUSED = [
    (
        "steps: !!python/object/apply:os.system ['echo hi']\n",
        [
            (
                "p.yaml:1:8: YAML tag '!!python/object/apply:os.system' is not allowed: "
                "protocols are data, not code"
            )
        ],
    ),
    (
        "x: !!python/object:os.system {}\n",
        [
            (
                "p.yaml:1:4: YAML tag '!!python/object:os.system' is not allowed: "
                "protocols are data, not code"
            )
        ],
    ),
    (
        "name: !foo bar\n",
        ["p.yaml:1:7: YAML tag '!foo' is not allowed: protocols are data, not code"],
    ),
    (
        "a:\n  - !!python/name:os.system\n",
        [
            (
                "p.yaml:2:5: YAML tag '!!python/name:os.system' is not allowed: "
                "protocols are data, not code"
            )
        ],
    ),
    (
        "? !!python/tuple [1, 2]\n: x\n",
        ["p.yaml:1:3: mapping keys must be plain names, not lists or mappings"],
    ),
    (
        "data: !!binary aGVsbG8=\n",
        [
            (
                "p.yaml:1:7: YAML tag '!!binary' is not supported here; "
                "write a plain string, number, list or mapping"
            )
        ],
    ),
    (
        "n: !!int abc\n",
        ["p.yaml:1:4: cannot read 'abc' as !!int"],
    ),
    (
        "name: a\nsteps: []\nobject: {}\nsteps: [1]\n",
        ["p.yaml:4:1: duplicate key 'steps' (first at line 2)"],
    ),
    (
        "object:\n  r: 1\n  r: 2\n  r: 3\n",
        [
            "p.yaml:3:3: duplicate key 'r' (first at line 2)",
            "p.yaml:4:3: duplicate key 'r' (first at line 2)",
        ],
    ),
    (
        "1: one\nyes: two\n~: three\n",
        [
            "p.yaml:1:1: mapping key '1' is read as a number; quote it to use it as a name",
            "p.yaml:2:1: mapping key 'yes' is read as a boolean; quote it to use it as a name",
            "p.yaml:3:1: mapping key '~' is read as null; quote it to use it as a name",
        ],
    ),
    (
        "? [a, b]\n: 1\n",
        ["p.yaml:1:3: mapping keys must be plain names, not lists or mappings"],
    ),
    ("", ["p.yaml:1:1: the file is empty; expected a mapping"]),
    ("# only a comment\n\n", ["p.yaml:1:1: the file is empty; expected a mapping"]),
    ("---\n", ["p.yaml:1:1: the file is empty; expected a mapping"]),
    (
        "- kind: ramp\n",
        ["p.yaml:1:1: the top level must be a mapping of 'name: value' entries, not a list"],
    ),
    (
        "just text\n",
        [
            (
                "p.yaml:1:1: the top level must be a mapping of 'name: value' entries, "
                "not the single value 'just text'"
            )
        ],
    ),
    (
        "steps:\n\t- kind: ramp\n",
        [
            (
                "p.yaml:2:1: YAML syntax error: found character '\\t' that cannot start any token "
                "(while scanning for the next token); use spaces, not tabs"
            )
        ],
    ),
    (
        "steps: [1, 2\nname: x\n",
        [
            (
                "p.yaml:2:5: YAML syntax error: expected ',' or ']', but got ':' "
                "(while parsing a flow sequence at line 1)"
            )
        ],
    ),
    (
        "name: x\n- kind: ramp\n",
        [
            (
                "p.yaml:2:1: YAML syntax error: expected <block end>, but found '-' "
                "(while parsing a block mapping at line 1)"
            )
        ],
    ),
    (
        "name: x\n---\nname: y\n",
        [
            (
                "p.yaml:2:1: YAML syntax error: found another document "
                "(expected a single document in the stream at line 1)"
            )
        ],
    ),
    ("step: *nowhere\n", ["p.yaml:1:7: YAML syntax error: found undefined alias 'nowhere'"]),
    ("name: \x07\n", ["p.yaml:1:7: YAML syntax error: character #x0007 is not allowed"]),
    (
        "a: &a\n  b: *a\n",
        ["p.yaml:2:6: alias '*a' is used inside its own anchor; data cannot loop"],
    ),
    (
        "base: &b {x: 1}\nstep: {<<: *b, <<: 3}\n",
        [("p.yaml:2:20: a '<<' merge needs a mapping or a list of mappings, e.g. '<<: *defaults'")],
    ),
]


@pytest.mark.parametrize(("text", "expected"), _REFUSED)
def test_refused_with_located_problems(text: str, expected: list[str]) -> None:
    with pytest.raises(ValidationFailed) as info:
        load_yaml(text, "p.yaml")
    assert [str(p) for p in info.value.problems] == expected


def test_unsafe_tags_are_never_executed(tmp_path: Path) -> None:
    target = tmp_path / "pwned"
    with pytest.raises(ValidationFailed):
        load_yaml(f"x: !!python/object/apply:os.mkdir ['{target}']\n", "p.yaml")
    assert not target.exists()


def test_all_problems_are_collected_and_sorted() -> None:
    problems = _refusals(
        """\
        a: 1
        b: !foo x
        a: 2
        c:
          - !!python/object:x {}
          - 1: y
        """
    )
    assert problems == [
        "p.yaml:2:4: YAML tag '!foo' is not allowed: protocols are data, not code",
        "p.yaml:3:1: duplicate key 'a' (first at line 1)",
        "p.yaml:5:5: YAML tag '!!python/object:x' is not allowed: protocols are data, not code",
        "p.yaml:6:5: mapping key '1' is read as a number; quote it to use it as a name",
    ]


def test_a_problem_repeated_through_aliases_is_reported_once() -> None:
    problems = _refusals("bad: &b [!foo x]\nuse: [*b, *b, *b]\n")
    assert problems == ["p.yaml:1:10: YAML tag '!foo' is not allowed: protocols are data, not code"]


# --- bounds -------------------------------------------------------------------------------


def test_oversized_text_is_refused_before_parsing() -> None:
    text = "a: [" + "1," * (MAX_BYTES // 2) + "]\n"
    problems = _refusals(text)
    assert problems == [f"p.yaml:1:1: file is {len(text)} bytes; the limit is 1000000 bytes"]


def test_size_limit_counts_utf8_bytes_not_characters() -> None:
    text = "a: " + "é" * (MAX_BYTES // 2)  # fewer characters than the limit, more bytes
    assert len(text) < MAX_BYTES
    assert _refusals(text) == [
        f"p.yaml:1:1: file is {len(text.encode())} bytes; the limit is 1000000 bytes"
    ]


def test_deep_nesting_is_refused_while_composing() -> None:
    text = "a: " + "[" * 100_000  # would exhaust Python's recursion limit in a naive composer
    problems = _refusals(text)
    assert problems == [f"p.yaml:1:{3 + MAX_DEPTH}: nesting is deeper than {MAX_DEPTH} levels"]


def test_nesting_at_the_limit_is_accepted() -> None:
    depth = MAX_DEPTH - 1  # the top-level mapping is level 1
    doc = load_yaml("a: " + "[" * depth + "]" * depth + "\n", "p.yaml")
    inner = doc.data["a"]
    for _ in range(depth - 1):
        inner = inner[0]
    assert inner == []


def test_deep_nesting_built_from_aliases_is_refused() -> None:
    half = MAX_DEPTH - 10
    text = f"x: &x {'[' * half}{']' * half}\ny: {'[' * half}*x{']' * half}\n"
    problems = _refusals(text)
    assert len(problems) == 1 and problems[0].endswith(f"nesting is deeper than {MAX_DEPTH} levels")


def _billion_laughs() -> str:
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for prev, name in zip("abcdefgh", "bcdefghi"):
        lines.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def test_billion_laughs_is_refused_by_the_node_budget() -> None:
    problems = _refusals(_billion_laughs())
    assert len(problems) == 1
    # Levels a..e expand to ~75k nodes; the budget runs out in the second '*e' of line f.
    assert problems[0].startswith(
        f"p.yaml:6:12: too many YAML nodes after alias expansion (more than {MAX_NODES})"
    )


def test_too_many_plain_nodes_are_refused_while_composing(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(source, "MAX_NODES", 100)  # the real budget takes seconds to parse
    text = "a: [" + ",".join(["1"] * 150) + "]\n"
    assert _refusals(text) == ["p.yaml:1:199: too many YAML nodes (more than 100)"]


def test_the_node_budget_counts_alias_expansion(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(source, "MAX_NODES", 100)
    text = "a: &a [1, 2, 3, 4, 5, 6, 7, 8, 9]\nb: [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
    assert _refusals(text) == [
        (
            "p.yaml:2:37: too many YAML nodes after alias expansion (more than 100); "
            "aliases repeat the data they refer to"
        )
    ]


# --- any text: a SourceDoc or located problems, never another exception -------------------

_PIECES = [
    "a", "b", ":", " ", "\n", "  ", "- ", "[", "]", "{", "}", ",", "&x ", "*x", "<<: ", "!!int ",
    "!foo ", "!!python/object:x ", "\t", "? ", "'", '"', "1", "yes", "~", "#", "---\n", "|\n",
    "\x00", "é", "=",
]  # fmt: skip


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(_PIECES), max_size=30).map("".join))
def test_any_text_loads_or_fails_with_located_problems(text: str) -> None:
    try:
        doc = load_yaml(text, "p.yaml")
    except ValidationFailed as exc:
        assert exc.problems
        assert all(p.line >= 1 and p.col >= 1 and p.message for p in exc.problems)
    else:
        assert isinstance(doc.data, dict)
        assert all(doc.locate(loc) == pos for loc, pos in doc.value_positions.items())
