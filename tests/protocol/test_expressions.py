"""The protocol's expression language: values against Python's own arithmetic, refusals,
located messages, NaN instead of exceptions, derived-measure order, and ``${...}`` fields."""

from __future__ import annotations

import ast
import math
import random
from collections.abc import Callable
from pathlib import Path

import pytest

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.protocol import expression_nodes, expression_parser, expressions
from softgrip_lab.protocol.expressions import (
    ExpressionError,
    check_names,
    condition,
    evaluation_order,
    field_value,
    find_placeholders,
    parse,
)

ENV = {"x": 2.5, "y": -1.5, "peak_N": 4.0, "z": 0.0, "n": 3.0}
WHERE = "measures.ratio.expr"


def value(text: str, values: dict[str, float] | None = None) -> float | bool:
    return parse(text, WHERE).evaluate(ENV if values is None else values)


def refusal(text: str, where: str = WHERE) -> ExpressionError:
    with pytest.raises(ExpressionError) as info:
        parse(text, where)
    return info.value


# --- Python's arithmetic as the oracle, on the same strings ---------------------------------

# Exponents stay small so that Python's exact integers never grow past a float.
_EXPONENTS = ["0", "1", "2", "3", "-1", "-2", "0.5", "2**2", "2**-1", "(1/2)", "-0.5"]
_ATOMS = ["0", "1", "2", "3", "7", "0.5", "2.5e-1", "1E2", ".5", "4.", "x", "y", "z", "n", "peak_N"]


def _arith(rng: random.Random, depth: int, powers: bool = True) -> str:
    if depth == 0:
        return rng.choice(_ATOMS)
    kind = rng.choice(["bin", "bin", "bin", "unary", "paren", "pow", "call"])
    sub = _arith(rng, depth - 1, powers)
    if kind == "bin":
        op = rng.choice(["+", "-", "*", "/"])
        return f"{sub}{rng.choice(['', ' '])}{op} {_arith(rng, depth - 1, powers)}"
    if kind == "unary":
        return f"{rng.choice(['-', '+', '- '])}{sub}"
    if kind == "pow" and powers:
        base = rng.choice([rng.choice(_ATOMS), f"({_arith(rng, depth - 1, powers=False)})"])
        return f"{base}**{rng.choice(_EXPONENTS)}"
    if kind == "call":
        func = rng.choice(["abs", "min", "max", "sqrt", "log", "exp"])
        count = rng.randint(2, 3) if func in ("min", "max") else 1
        args = [sub] + [_arith(rng, depth - 1, powers) for _ in range(count - 1)]
        return f"{func}({', '.join(args)})"
    return f"({sub})"


def _condition(rng: random.Random, depth: int) -> str:
    kind = rng.choice(["cmp", "cmp", "chain", "not", "and", "or", "paren"] if depth else ["cmp"])
    ops = ["<", "<=", ">", ">=", "==", "!="]
    if kind == "cmp":
        return f"{_arith(rng, 2)} {rng.choice(ops)} {_arith(rng, 2)}"
    if kind == "chain":
        a, b, c = (_arith(rng, 1) for _ in range(3))
        return f"{a} {rng.choice(ops)} {b} {rng.choice(ops)} {c}"
    if kind == "not":
        return f"not {_condition(rng, depth - 1)}"
    if kind == "paren":
        return f"({_condition(rng, depth - 1)})"
    return f"{_condition(rng, depth - 1)} {kind} {_condition(rng, depth - 1)}"


def _real(func: Callable[..., float]) -> Callable[..., float]:
    """``func`` refusing a complex argument, as the language has no complex numbers."""

    def call(*args: float) -> float:
        if any(isinstance(arg, complex) for arg in args):
            raise ValueError("complex")
        return func(*args)

    return call


def _python(text: str) -> object:
    """The test's oracle: Python itself on the same text (never done by the package)."""
    funcs = {
        "abs": abs,
        "min": min,
        "max": max,
        "sqrt": math.sqrt,
        "log": math.log,
        "exp": math.exp,
    }
    scope = {name: _real(func) for name, func in funcs.items()}
    return eval(text, {"__builtins__": {}}, {**scope, **ENV})


def _agrees(ours: float, theirs: float) -> bool:
    if math.isnan(theirs):
        return math.isnan(ours)
    return ours == theirs or math.isclose(ours, theirs, rel_tol=1e-9, abs_tol=1e-300)


def test_arithmetic_matches_python_on_generated_expressions() -> None:
    rng, compared, nan_cases = random.Random(15), 0, 0
    for _ in range(1500):
        text = _arith(rng, rng.randint(1, 4))
        ours = value(text)
        assert isinstance(ours, float)
        try:
            theirs = _python(text)
        except (ZeroDivisionError, ValueError):  # Python raises; the language gives NaN
            assert math.isnan(ours), text
            nan_cases += 1
            continue
        except OverflowError:
            assert math.isinf(ours) or math.isnan(ours), text
            continue
        if isinstance(theirs, complex):  # a negative base to a fractional power
            assert math.isnan(ours), text
            nan_cases += 1
            continue
        assert _agrees(ours, float(theirs)), (text, ours, theirs)
        compared += 1
    assert compared > 1000 and nan_cases > 20  # the oracle really judged most of them


def test_conditions_match_python_on_generated_expressions() -> None:
    rng, compared = random.Random(14), 0
    for _ in range(800):
        text = _condition(rng, rng.randint(0, 3))
        try:
            theirs = _python(text)
        except (ZeroDivisionError, ValueError, OverflowError, TypeError):
            continue  # Python cannot answer; NaN behaviour is tested on its own below
        ours = value(text)
        assert isinstance(ours, bool) and ours == theirs, (text, ours, theirs)
        compared += 1
    assert compared > 500


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("-2**2", -4.0),
        ("2**3**2", 512.0),
        ("(2**3)**2", 64.0),
        ("2**-1", 0.5),
        ("-2**-2", -0.25),
        ("1 - 2 - 3", -4.0),
        ("8 / 4 / 2", 1.0),
        ("2 + 3 * 4", 14.0),
        ("(2 + 3) * 4", 20.0),
        ("--3", 3.0),
        ("1.5e3 + 2E-1 + .5 + 4.", 1504.7),
        ("max(1, 5, 3) - min(4, -2)", 7.0),
        ("sqrt(16) + abs(-2) + log(exp(3))", 9.0),
    ],
)
def test_precedence_and_values(text: str, expected: float) -> None:
    assert value(text) == pytest.approx(expected)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("1 < 2 < 3", True),
        ("3 > 2 > 2", False),
        ("not 1 > 2 and 2 > 1", True),
        ("1 > 2 or 2 > 1 and 1 > 2", False),
        ("not (1 > 2 or 2 > 1)", False),
        ("peak_N == 4 and x != 2.5", False),
    ],
)
def test_comparisons_and_booleans(text: str, expected: bool) -> None:
    result = value(text)
    assert isinstance(result, bool) and result is expected
    assert parse(text, WHERE).kind == "bool"


# --- refusals -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "column", "reason"),
    [
        ("a.b", 1, "attribute access"),
        ("x[0]", 1, "subscripts"),
        ("lambda: 1", 0, "'lambda' is not allowed"),
        ("x if y else z", 2, "'if' is not allowed"),
        ("__import__(1)", 0, "unknown function '__import__'"),
        ("__import__('os')", 11, "strings are not allowed"),
        ("open(x)", 0, "unknown function 'open'"),
        ("eval(x)", 0, "unknown function 'eval'"),
        ('"peak_N"', 0, "strings are not allowed"),
        ("max(x, key=y)", 7, "max() takes no keyword arguments ('key=')"),
        ("2 ^ 3", 2, "write '**'"),
        ("x // 2", 2, "floor division"),
        ("x = 1", 2, "compare with '=='"),
        ("x % 2", 2, "remainder"),
        ("x && y", 2, "'and'"),
        ("x ; y", 2, "character ';'"),
        ("2x", 1, "expected an operator or the end of the expression, got 'x'"),
        ("x +", 3, "ends too early"),
        ("(x + 1", 6, "')' to close the '(' at column 1"),
        ("max(x y)", 6, "',' or ')' in the call to max()"),
        ("sqrt(x, y)", 0, "sqrt() takes exactly 1 argument, got 2"),
        ("min()", 0, "min() takes at least 1 argument, got 0"),
        ("sqrt + 1", 0, "'sqrt' is a function"),
        ("  ", 0, "the expression is empty"),
        ("1e999", 0, "too large"),
        ("(x > 0) + 1", 1, "'+' needs a number here, not a condition"),
        ("x and y > 0", 0, "'and' needs a condition here, not a number"),
        ("not x", 4, "'not' needs a condition"),
        ("sqrt(x > 1)", 5, "sqrt() needs a number"),
        ("-(x < y)", 2, "'-' needs a number"),
        ("(x < y) < 1", 1, "'<' needs a number"),
    ],
)
def test_refusals_are_located(text: str, column: int, reason: str) -> None:
    error = refusal(text)
    assert error.column == column and reason in error.reason
    lines = str(error).splitlines()
    assert lines[0] == f"{WHERE}, column {column + 1}: {error.reason}"
    assert lines[1] == f"    {text}" and lines[2] == "    " + " " * column + "^"


def test_size_and_nesting_are_bounded_before_any_recursion_overflows() -> None:
    assert value(" + ".join(["1"] * 100)) == 100.0  # a long chain is fine
    assert value("(" * 15 + "x" + ")" * 15) == 2.5
    error = refusal(" + ".join(["1"] * 101))
    assert "longer than 200" in error.reason and error.column == 400
    assert "nests deeper than 32" in refusal("(" * 40 + "x" + ")" * 40).reason
    assert "nests deeper than 32" in refusal("-" * 40 + "x").reason
    assert "nests deeper than 32" in refusal("not " * 40 + "x > 0").reason


def test_the_caret_stays_under_the_culprit_in_a_multi_line_field() -> None:
    text = "peak_N /\n\tforce_N ^ 2"  # a YAML block scalar may hold a newline and a tab
    lines = str(refusal(text)).splitlines()
    assert lines[1] == "    peak_N /  force_N ^ 2" and lines[2].index("^") == 4 + 18


def test_an_expression_error_is_the_invalid_input_error() -> None:
    error = refusal("1 +")
    assert isinstance(error, ConfigError) and error.exit_code == 2


def test_unknown_function_suggests_the_close_one() -> None:
    error = refusal("2 * sqr(peak_N)")
    assert error.reason == "unknown function 'sqr'; did you mean 'sqrt'?" and error.column == 4
    assert "the functions are abs, min, max" in refusal("frobnicate(1)").reason


def test_check_names_locates_the_unknown_name_and_suggests() -> None:
    expr = parse("peak_pulout_N / grasp_force_N", WHERE)
    known = ["peak_pullout_N", "grasp_force_N"]
    with pytest.raises(ExpressionError) as info:
        check_names(expr, known, WHERE)
    assert info.value.reason == "unknown name 'peak_pulout_N'; did you mean 'peak_pullout_N'?"
    assert str(info.value).startswith(f"{WHERE}, column 1: ")
    check_names(parse("peak_pullout_N / grasp_force_N", WHERE), known, WHERE)  # no error


def test_check_names_reports_the_leftmost_unknown_name() -> None:
    with pytest.raises(ExpressionError) as info:
        check_names(parse("x + bbb * aaa", WHERE), ["x"], "measures.m.expr")
    assert "'bbb'" in info.value.reason and info.value.column == 4
    assert info.value.where == "measures.m.expr"


def test_evaluate_refuses_a_missing_value_at_its_column() -> None:
    with pytest.raises(ExpressionError) as info:
        parse("x + peak_n", WHERE).evaluate(ENV)
    assert info.value.reason == "unknown name 'peak_n'; did you mean 'peak_N'?"
    assert info.value.column == 4


def test_names_are_the_free_names_only() -> None:
    expr = parse("max(peak_N, x) / sqrt(x) > n", WHERE)
    assert expr.names() == frozenset({"peak_N", "x", "n"})
    assert parse("2 ** 3", WHERE).names() == frozenset()
    assert hash(expr) == hash(parse("max(peak_N, x) / sqrt(x) > n", WHERE))


def test_the_engine_never_calls_eval_exec_or_compile() -> None:
    for module in (expressions, expression_parser, expression_nodes):
        tree = ast.parse(Path(str(module.__file__)).read_text())
        called = {
            node.func.id
            for node in ast.walk(tree)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
        }
        assert not called & {"eval", "exec", "compile", "__import__"}, module.__name__


# --- NaN instead of exceptions --------------------------------------------------------------


@pytest.mark.parametrize(
    "text", ["1 / 0", "0 / 0", "x / z", "log(0)", "log(y)", "sqrt(y)", "(-8) ** (1/3)", "0 ** -1"]
)
def test_no_real_result_gives_nan(text: str) -> None:
    result = value(text)
    assert isinstance(result, float) and math.isnan(result)


@pytest.mark.parametrize(
    ("text", "expected"),
    [("exp(1000)", math.inf), ("10 ** 400", math.inf), ("(-10) ** 401", -math.inf)],
)
def test_overflow_gives_an_infinity(text: str, expected: float) -> None:
    assert value(text) == expected


def test_an_empty_input_makes_the_result_empty() -> None:
    values = {"a": None, "b": 2.0, "c": math.nan}
    expr = parse("max(a, b)", WHERE)
    assert math.isnan(float(expr.evaluate(values)))
    assert math.isnan(float(parse("min(b, c)", WHERE).evaluate(values)))
    assert math.isnan(float(parse("min(c, b)", WHERE).evaluate(values)))  # order does not matter
    assert math.isnan(float(parse("abs(a) + 1", WHERE).evaluate(values)))


def test_comparisons_with_nan_are_false_except_not_equal() -> None:
    values = {"m": math.nan}
    for op in ("<", "<=", ">", ">=", "=="):
        assert parse(f"m {op} 1", WHERE).evaluate(values) is False
    assert parse("m != 1", WHERE).evaluate(values) is True


# --- derived measures -----------------------------------------------------------------------


def _derived(**texts: str) -> dict[str, expressions.Expression]:
    return {name: parse(text, f"measures.{name}.expr") for name, text in texts.items()}


def _where(name: str) -> str:
    return f"measures.{name}.expr"


def test_evaluation_order_puts_each_after_what_it_reads() -> None:
    exprs = _derived(c="b * 2", ratio="peak_N / force_N", b="a + 1", a="peak_N - 1")
    order = evaluation_order(exprs, ["peak_N", "force_N"], _where)
    assert order == ["a", "b", "c", "ratio"]
    values: dict[str, float | None] = {"peak_N": 6.0, "force_N": 3.0}
    for name in order:
        values[name] = float(exprs[name].evaluate(values))
    assert values["c"] == 12.0 and values["ratio"] == 2.0


def test_independent_derived_measures_keep_their_order() -> None:
    exprs = _derived(z="p", y="p * 2", x="p + y")
    assert evaluation_order(exprs, ["p"], _where) == ["z", "y", "x"]


@pytest.mark.parametrize(
    ("texts", "where", "chain", "column"),
    [
        ({"a": "b + 1", "b": "a * 2"}, "measures.a.expr", "a -> b -> a", 0),
        ({"a": "p + a"}, "measures.a.expr", "a -> a", 4),
        (
            {"q": "p", "a": "2 * b", "b": "c", "c": "q + a"},
            "measures.a.expr",
            "a -> b -> c -> a",
            4,
        ),
    ],
)
def test_cycles_are_refused_naming_the_cycle(
    texts: dict[str, str], where: str, chain: str, column: int
) -> None:
    with pytest.raises(ExpressionError) as info:
        evaluation_order(_derived(**texts), ["p"], _where)
    assert info.value.reason == f"derived measures form a cycle: {chain}"
    assert info.value.where == where and info.value.column == column


def test_evaluation_order_refuses_unknown_and_clashing_names() -> None:
    with pytest.raises(
        ExpressionError, match=r"measures\.r\.expr, column 5: unknown name 'peek_N'"
    ):
        evaluation_order(_derived(r="1 + peek_N"), ["peak_N"], _where)
    with pytest.raises(ConfigError, match=r"measures\.peak_N\.expr: 'peak_N' is both derived"):
        evaluation_order(_derived(peak_N="2"), ["peak_N"], _where)


# --- ${...} in fields and when: -------------------------------------------------------------


def test_find_placeholders_gives_spans_and_expressions() -> None:
    text = "from ${a + 1} to ${2 * b}"
    found = find_placeholders(text, "steps[0].note")
    assert [(start, end) for start, end, _ in found] == [(5, 13), (17, 25)]
    assert [text[s:e] for s, e, _ in found] == ["${a + 1}", "${2 * b}"]
    assert [expr.evaluate({"a": 1, "b": 4}) for _, _, expr in found] == [2.0, 8.0]
    assert find_placeholders("no placeholder, $5", "steps[0].note") == []


def test_errors_inside_a_placeholder_point_into_the_whole_field() -> None:
    with pytest.raises(ExpressionError) as info:
        find_placeholders("a ${2 ^ x}", "steps[1].distance_mm")
    assert info.value.column == 6 and info.value.text == "a ${2 ^ x}"
    with pytest.raises(ExpressionError, match="'\\$\\{' is not closed"):
        find_placeholders("${2 * x", "steps[1].distance_mm")
    with pytest.raises(ExpressionError, match="the expression is empty"):
        find_placeholders("${ }", "steps[1].distance_mm")


def test_field_value_of_a_whole_placeholder() -> None:
    params = {"travel_mm": 12.5, "slope": 9}
    assert field_value("${2 * travel_mm}", params, "steps[3].distance_mm") == 25.0
    assert field_value("  ${slope / 2} ", params, "steps[3].slope_deg_s") == 4.5
    result = field_value("${slope}", params, "steps[3].times")
    assert isinstance(result, float) and result == 9.0


@pytest.mark.parametrize(
    ("text", "column", "reason"),
    [
        ("${a} mm", 5, "a numeric field holds one ${...} and nothing around it"),
        ("x${a}", 0, "a numeric field holds one ${...} and nothing around it"),
        ("${a}${a}", 4, "a numeric field holds one ${...} and nothing around it"),
        ("12", 0, "expected a number or one ${...} expression"),
        ("${a > 1}", 0, "expected a number, not a condition"),
        ("${1 / (a - 2)}", 0, "evaluates to nan, not a finite number, with a=2"),
        ("${travle}", 2, "unknown name 'travle'; did you mean 'travel'?"),
    ],
)
def test_field_value_refusals(text: str, column: int, reason: str) -> None:
    with pytest.raises(ExpressionError) as info:
        field_value(text, {"a": 2, "travel": 1}, "steps[3].distance_mm")
    assert info.value.column == column and info.value.reason == reason
    assert info.value.where == "steps[3].distance_mm"


@pytest.mark.parametrize(
    ("text", "preshape", "expected"),
    [
        ("${preshape_deg} > 0", 5.0, True),
        ("${preshape_deg} > 0", 0.0, False),
        ("${preshape_deg > 0 and cycle == 1}", 5.0, True),
        ("preshape_deg >= 5 or not ${cycle} < 2", 1.0, False),
    ],
)
def test_when_conditions(text: str, preshape: float, expected: bool) -> None:
    expr = condition(text, "steps[2].when")
    assert expr.names() <= {"preshape_deg", "cycle"}
    assert expr.evaluate({"preshape_deg": preshape, "cycle": 1}) is expected


def test_when_errors_point_into_the_users_text() -> None:
    with pytest.raises(ExpressionError) as info:
        condition("${preshape_deg} >> 0", "steps[2].when")
    assert info.value.column == 17 and info.value.text == "${preshape_deg} >> 0"
    with pytest.raises(ExpressionError, match="expected a condition such as 'x > 0'"):
        condition("${preshape_deg}", "steps[2].when")
    with pytest.raises(ExpressionError) as info:
        check_names(condition("${presahpe_deg} > 0", "steps[2].when"), ["preshape_deg"], "w")
    assert info.value.column == 2 and "did you mean 'preshape_deg'" in info.value.reason
