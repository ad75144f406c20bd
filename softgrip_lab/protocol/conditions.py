"""``when:`` on a step: run it only where a condition over parameters holds.

The condition (``"${preshape_deg} > 0"``, or ``"preshape_deg > 0 and mu < 3"``) is parsed and
its names checked against the declared parameters when the protocol is validated; at each sweep
point it is evaluated with that point's values, and a step whose condition is false is skipped:
it keeps its place in the step list (indexes, ids and windows stay those of the file) and the
trial's ``events.jsonl`` says ``step_skipped`` instead of ``step_start`` / ``step_end``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from softgrip_lab.core.errors import Problem
from softgrip_lab.protocol.expressions import ExpressionError, check_names, condition
from softgrip_lab.protocol.fields import CONDITION_KEY, field_where
from softgrip_lab.protocol.source import SourceDoc

CYCLE_HINT = "; ${cycle} exists only inside a repeat: block"


def step_where(doc: SourceDoc, path: Sequence[str | int]) -> str:
    """``steps[2] (pull): distance_mm`` for a step's field, ``object.y_mm`` for others."""
    if len(path) >= 2 and path[0] == "steps" and isinstance(path[1], int):
        steps = doc.data.get("steps")
        step = steps[path[1]] if isinstance(steps, list) and path[1] < len(steps) else None
        kind = step.get("kind") if isinstance(step, dict) else None
        head = f"steps[{path[1]}]" + (f" ({kind})" if isinstance(kind, str) else "")
        rest = field_where(tuple(path[2:]))
        return f"{head}: {rest}" if rest else head
    return field_where(tuple(path))


def expression_problem(doc: SourceDoc, path: Sequence[str | int], exc: ExpressionError) -> Problem:
    """A located problem for a bad expression: at its column when the field is on one line."""
    line, col = doc.locate(path)
    lines = doc.text.splitlines()
    source = lines[line - 1] if 0 < line <= len(lines) else ""
    quoted = source[col - 1 : col] in ("'", '"')
    if exc.text and exc.text in source:
        col += int(quoted) + exc.column
    reason = exc.reason + (CYCLE_HINT if "unknown name 'cycle'" in exc.reason else "")
    return Problem(doc.path, line, col, f"{step_where(doc, path)} '{exc.text}': {reason}")


def condition_problems(doc: SourceDoc, params: Mapping[str, Any]) -> list[Problem]:
    """Every step's ``when:`` parsed, its names known parameters holding numbers."""
    steps = doc.data.get("steps")
    problems = []
    for i, step in enumerate(steps if isinstance(steps, list) else []):
        text = step.get(CONDITION_KEY) if isinstance(step, dict) else None
        if not isinstance(text, str):
            continue  # absent, or not a string: the step's model says so
        path = ("steps", i, CONDITION_KEY)
        try:
            _checked(text, field_where(path), params)
        except ExpressionError as exc:
            problems.append(expression_problem(doc, path, exc))
    return problems


def _checked(text: str, where: str, params: Mapping[str, Any]) -> None:
    expr = condition(text, where)
    check_names(expr, params, where)
    for name in sorted(expr.names(), key=expr.column_of):
        value = params[name]
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            reason = f"parameter '{name}' is {value!r}, not a number"
            raise ExpressionError(where, text, expr.column_of(name), reason)


def holds(text: str | None, values: Mapping[str, Any]) -> bool:
    """Whether a (validated) ``when:`` condition holds with ``values``; no condition holds."""
    if text is None:
        return True
    expr = condition(text, CONDITION_KEY)
    numbers = {n: float(values[n]) for n in expr.names()}
    return bool(expr.evaluate(numbers))
