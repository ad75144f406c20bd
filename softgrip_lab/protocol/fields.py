"""``${...}`` in a field: a parameter reference or an expression over parameters.

``${name}`` is substituted as it always was (the value keeps its type: a number, a string, a
boolean). Anything else between ``${`` and ``}`` is an expression of
:mod:`softgrip_lab.protocol.expressions` (``${2 * travel_mm}``, ``${slope / 2}``): a field that
is exactly one placeholder becomes the number it evaluates to at that sweep point, then is
validated like a literal (type, limits, units); placeholders inside a longer text are written
into it. An expression that does not parse, names no declared numeric parameter, or has no
finite value is a problem located at its field, never an exception.

``when:`` conditions of steps are not substituted at all: :mod:`softgrip_lab.protocol.conditions`
evaluates them with the values.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

from softgrip_lab.protocol.expressions import (
    Expression,
    ExpressionError,
    check_names,
    field_value,
    find_placeholders,
)

REF = re.compile(r"\$\{\s*([A-Za-z_][A-Za-z0-9_]*)\s*\}")
WHOLE_REF = re.compile(r"^\$\{\s*([A-Za-z_][A-Za-z0-9_]*)\s*\}$")
CONDITION_KEY = "when"


def is_condition(path: tuple) -> bool:
    """Whether ``path`` is a step's ``when:`` (``("steps", 3, "when")``), never substituted."""
    return len(path) == 3 and path[0] == "steps" and path[2] == CONDITION_KEY


def _plain(text: str) -> bool:
    """Whether every ``${...}`` of ``text`` is a plain name: substituted as before expressions."""
    return text.count("${") == len(REF.findall(text))


def field_refs(text: str) -> set[str]:
    """The parameter names a field string reads (names of its expressions included)."""
    if _plain(text):
        return set(REF.findall(text))
    try:
        placeholders = find_placeholders(text, "")
    except ExpressionError:
        return set(REF.findall(text))
    return {name for _, _, expr in placeholders for name in expr.names()}


def _numbers(values: Mapping[str, Any]) -> dict[str, float]:
    """The parameters an expression may read: numbers (booleans are not numbers here)."""
    return {
        k: float(v)
        for k, v in values.items()
        if isinstance(v, (int, float)) and not isinstance(v, bool)
    }


def _shown(value: float) -> str:
    return str(int(value)) if value.is_integer() and abs(value) < 1e15 else repr(value)


def fill_text(text: str, values: Mapping[str, Any], path: tuple, out: list) -> Any:
    """The value of field ``text`` at ``path`` with ``values`` substituted; problems (an
    unknown name as ``(path, name)``, a bad expression as ``(path, ExpressionError)``) are
    appended to ``out`` and leave the text as it is."""
    if _plain(text):
        out.extend((path, name) for name in REF.findall(text) if name not in values)
        whole = WHOLE_REF.match(text)
        if whole:
            return values.get(whole.group(1), text)
        return REF.sub(lambda m: str(values.get(m.group(1), m.group(0))), text)
    where = field_where(path)
    try:
        placeholders = find_placeholders(text, where)
        for _, _, expr in placeholders:
            check_names(expr, values, where)
        start, end, _ = placeholders[0]
        if len(placeholders) == 1 and not (text[:start] + text[end:]).strip():
            return field_value(
                text, _numbers(expr_values(placeholders, text, values, where)), where
            )
        return _written(text, placeholders, values, where)
    except ExpressionError as exc:
        out.append((path, exc))
        return text


def expr_values(
    placeholders: list[tuple[int, int, Expression]],
    text: str,
    values: Mapping[str, Any],
    where: str,
) -> Mapping[str, Any]:
    """``values``, once every name the expressions read is known to be a number."""
    for start, end, expr in placeholders:
        if REF.fullmatch(text, start, end):
            continue  # a plain ${name} inside a text: written as the parameter's text
        for name in sorted(expr.names(), key=expr.column_of):
            value = values[name]
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                reason = f"parameter '{name}' is {value!r}, not a number"
                raise ExpressionError(where, text, expr.column_of(name), reason)
    return values


def _written(
    text: str,
    placeholders: list[tuple[int, int, Expression]],
    values: Mapping[str, Any],
    where: str,
) -> str:
    """``text`` with each placeholder replaced by its value (a name by the parameter's text)."""
    numbers = _numbers(expr_values(placeholders, text, values, where))
    pieces, pos = [], 0
    for start, end, expr in placeholders:
        pieces.append(text[pos:start])
        ref = REF.fullmatch(text, start, end)
        if ref:
            pieces.append(str(values[ref.group(1)]))
        else:
            value = expr.evaluate(numbers)
            if isinstance(value, bool) or not math.isfinite(value):
                why = "a condition" if isinstance(value, bool) else f"{value}"
                reason = f"evaluates to {why}, not a finite number"
                raise ExpressionError(where, text, start, reason)
            pieces.append(_shown(value))
        pos = end
    return "".join(pieces) + text[pos:]


def field_where(path: tuple) -> str:
    """``steps[2].distance_mm`` for ``("steps", 2, "distance_mm")``."""
    out = ""
    for elem in path:
        out += f"[{elem}]" if isinstance(elem, int) else (f".{elem}" if out else str(elem))
    return out
