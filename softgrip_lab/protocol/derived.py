"""Derived measures: ``ratio: {expr: "peak_pullout_N / grasp_force_N"}``.

A derived measure is arithmetic (:mod:`softgrip_lab.protocol.expressions`, never ``eval``) over
the trial's other measures, derived ones included, and the protocol's numeric parameters at the
trial's sweep point. It is parsed and its names checked at validation (located, with "did you
mean"), cycles are refused, and it is evaluated per trial after the plain measures; an empty
input or an operation without a real result (a division by zero) leaves it empty.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from functools import lru_cache
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from softgrip_lab.core.errors import Problem
from softgrip_lab.protocol.expressions import (
    Expression,
    ExpressionError,
    check_names,
    evaluation_order,
    parse,
)
from softgrip_lab.protocol.source import SourceDoc


class DerivedMeasure(BaseModel):
    """A named scalar per trial computed from other measures and numeric parameters."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    expr: str = Field(
        min_length=1,
        max_length=1000,
        description="Arithmetic over measures and numeric parameters: + - * / **, "
        "parentheses, abs min max sqrt log exp (e.g. 'peak_pullout_N / grip_N'); "
        "empty when an input is empty or there is no real result.",
    )


def _where(name: str) -> str:
    return f"measures.{name}.expr"


def _numeric(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def numeric_parameters(params: Mapping[str, Any]) -> dict[str, float]:
    """The parameters an expression may read: the numbers (not booleans nor strings)."""
    return {k: float(v) for k, v in params.items() if _numeric(v)}


@lru_cache(maxsize=256)
def _parsed(text: str, name: str) -> Expression:
    return parse(text, _where(name))


def derived_values(
    measures: Mapping[str, Any], values: Mapping[str, float], params: Mapping[str, Any]
) -> dict[str, float]:
    """Every derived measure of ``measures`` (name -> model), computed from the plain measures'
    ``values`` and ``params`` (a trial's parameters); NaN where there is no real result."""
    exprs = {
        name: _parsed(m.expr, name) for name, m in measures.items() if isinstance(m, DerivedMeasure)
    }
    if not exprs:
        return {}
    known: dict[str, float | None] = {**numeric_parameters(params), **values}
    # a name validated at the defaults can still be missing in a trial (a sweep point that
    # gives a parameter a string): it reads as empty, so the derived measure is empty too
    used = set().union(*(e.names() for e in exprs.values())) - exprs.keys()
    known.update(dict.fromkeys(used - known.keys()))
    for name in evaluation_order(exprs, known, _where):
        known[name] = float(exprs[name].evaluate(known))
    return {name: float(known[name]) for name in exprs}  # type: ignore[arg-type]


# --- validation --------------------------------------------------------------------------


def _expression_problem(doc: SourceDoc, name: str, exc: ExpressionError) -> Problem:
    """The problem at the very column of the expression text (past an opening quote)."""
    line, col = doc.locate(("measures", name, "expr"))
    lines = doc.text.splitlines()
    quoted = 0 < line <= len(lines) and lines[line - 1][col - 1 : col] in ("'", '"')
    return Problem(doc.path, line, col + int(quoted) + exc.column, f"{exc.where}: {exc.reason}")


def _parsed_exprs(
    doc: SourceDoc, measures: Mapping[str, Any]
) -> tuple[dict[str, Expression], list[Problem]]:
    exprs, problems = {}, []
    for name, m in measures.items():
        text = m.get("expr") if isinstance(m, dict) else None
        if not isinstance(text, str) or not text.strip():
            continue
        try:
            expr = parse(text, _where(name))
        except ExpressionError as exc:
            problems.append(_expression_problem(doc, name, exc))
            continue
        if expr.kind != "number":
            start = len(text) - len(text.lstrip())
            why = "expected arithmetic (a number), not a condition"
            problems.append(
                _expression_problem(doc, name, ExpressionError(_where(name), text, start, why))
            )
            continue
        exprs[name] = expr
    return exprs, problems


def _name_problems(
    doc: SourceDoc, exprs: Mapping[str, Expression], plain: set[str], params: Mapping[str, Any]
) -> Iterator[Problem]:
    """Unknown names, parameters that are no numbers, and names both a measure and a parameter."""
    numbers = set(numeric_parameters(params))
    known = plain | numbers | set(exprs)
    for name, expr in exprs.items():
        try:
            check_names(expr, known | set(params), _where(name))
        except ExpressionError as exc:
            yield _expression_problem(doc, name, exc)
            continue
        for used in sorted(expr.names(), key=expr.column_of):
            if used in params and used not in numbers:
                why = f"parameter '{used}' is {params[used]!r}, not a number"
            elif used in params and (used in plain or used in exprs):
                why = f"'{used}' is both a measure and a parameter; rename one"
            else:
                continue
            yield _expression_problem(
                doc, name, ExpressionError(_where(name), expr.text, expr.column_of(used), why)
            )


def derived_problems(doc: SourceDoc) -> list[Problem]:
    """Every problem of the derived measures of a protocol's raw data, located at its column."""
    measures = doc.data.get("measures")
    if not isinstance(measures, dict):
        return []
    params = doc.data.get("parameters")
    params = params if isinstance(params, dict) else {}
    exprs, problems = _parsed_exprs(doc, measures)
    plain = {n for n, m in measures.items() if not (isinstance(m, dict) and "expr" in m)}
    named = list(_name_problems(doc, exprs, plain, params))
    if problems or named or not exprs:
        return problems + named
    try:  # the names are known: what is left is a cycle
        evaluation_order(exprs, plain | set(numeric_parameters(params)), _where)
    except ExpressionError as exc:
        name = exc.where.removeprefix("measures.").removesuffix(".expr")
        problems.append(_expression_problem(doc, name, exc))
    return problems
