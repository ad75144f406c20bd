"""Arithmetic and conditions written in a protocol: derived measures, ``${...}`` and ``when:``.

Protocols are written without code, so this is a small language of its own, never Python's
``eval``: numbers (``2``, ``0.5``, ``1e-3``), parameter and measure names, ``+ - * / **``,
parentheses, ``< <= > >= == !=``, ``and or not``, and the functions ``abs min max sqrt log exp``
(``log`` is natural; ``min`` and ``max`` take any number of arguments). Precedence is Python's.
:mod:`softgrip_lab.protocol.expression_parser` says why it is a hand parser and not a walk over
``ast.parse``.

Every error is an :class:`ExpressionError` (a :class:`ConfigError`, exit 2) that names where the
expression is, quotes it, points at the column, and suggests a close name. Evaluation never
raises on the values: division by zero, ``log`` of a non-positive, ``sqrt`` of a negative (any
operation without a real result) give NaN, and an empty input (None or NaN) gives NaN, so a
measure that cannot be computed is empty with a reason and does not crash a run
(:mod:`softgrip_lab.protocol.expression_nodes` has the details).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.core.names import did_you_mean
from softgrip_lab.protocol.expression_nodes import FUNCTIONS, Name, Node, Value, Values, walk
from softgrip_lab.protocol.expression_parser import ExpressionError, parse_node

__all__ = [
    "FUNCTIONS",
    "Expression",
    "ExpressionError",
    "check_names",
    "condition",
    "evaluation_order",
    "field_value",
    "find_placeholders",
    "parse",
]


@dataclass(frozen=True)
class Expression:
    """A parsed expression; ``text`` is the whole field it came from, as messages quote it."""

    text: str
    where: str
    root: Node

    @property
    def kind(self) -> str:
        """``"number"`` for arithmetic, ``"bool"`` for a condition."""
        return self.root.kind

    def names(self) -> frozenset[str]:
        """The free names: parameters and measures it reads (not the functions it calls)."""
        return frozenset(node.id for node in walk(self.root) if isinstance(node, Name))

    def column_of(self, name: str) -> int:
        """The 0-based column of the first use of ``name`` in :attr:`text`."""
        return min(n.pos for n in walk(self.root) if isinstance(n, Name) and n.id == name)

    def evaluate(self, values: Values) -> Value:
        """The value (a float, or a bool for a condition); NaN where there is no real result."""
        check_names(self, values, self.where)
        return self.root.eval(values)


def parse(text: str, where: str) -> Expression:
    """The expression ``text`` found at ``where`` (for example ``measures.ratio.expr``)."""
    return Expression(text, where, parse_node(text, 0, len(text), where, text))


def check_names(expr: Expression, known: Collection[str], where: str) -> None:
    """Refuse, at its column, the first name of ``expr`` that is not in ``known``."""
    unknown = [name for name in expr.names() if name not in known]
    if unknown:
        name = min(unknown, key=expr.column_of)
        hint = did_you_mean(name, known)
        raise ExpressionError(
            where, expr.text, expr.column_of(name), f"unknown name '{name}'{hint}"
        )


# --- ${...} in a field ----------------------------------------------------------------------


def find_placeholders(text: str, where: str) -> list[tuple[int, int, Expression]]:
    """Each ``${...}`` in ``text``: its start, its end (past the ``}``) and its expression."""
    found, pos = [], text.find("${")
    while pos != -1:
        close = text.find("}", pos + 2)
        if close == -1:
            raise ExpressionError(where, text, pos, "'${' is not closed by '}'")
        expr = Expression(text, where, parse_node(text, pos + 2, close, where, text))
        found.append((pos, close + 1, expr))
        pos = text.find("${", close + 1)
    return found


def field_value(text: str, params: Mapping[str, float], where: str) -> float:
    """The number a numeric field ``"${...}"`` holds at one sweep point (ints come as floats).

    The field must be exactly one placeholder, spaces around it aside, holding arithmetic; a
    result that is not a finite number (NaN, an infinity) is refused here, as a literal would be.
    """
    expr = _whole_placeholder(text, where)
    if expr.kind != "number":
        raise ExpressionError(
            where, text, _first_visible(text), "expected a number, not a condition"
        )
    value = float(expr.evaluate(params))
    if not math.isfinite(value):
        shown = ", ".join(f"{n}={params[n]}" for n in sorted(expr.names()))
        why = f", with {shown}" if shown else ""
        raise ExpressionError(
            where, text, _first_visible(text), f"evaluates to {value}, not a finite number{why}"
        )
    return value


def _whole_placeholder(text: str, where: str) -> Expression:
    placeholders = find_placeholders(text, where)
    if not placeholders:
        raise ExpressionError(
            where, text, _first_visible(text), "expected a number or one ${...} expression"
        )
    start, end, expr = placeholders[0]
    stray = [i for i, c in enumerate(text) if not c.isspace() and not start <= i < end]
    if stray:
        raise ExpressionError(
            where, text, stray[0], "a numeric field holds one ${...} and nothing around it"
        )
    return expr


def _first_visible(text: str) -> int:
    return len(text) - len(text.lstrip())


def condition(text: str, where: str) -> Expression:
    """A ``when:`` condition: ``"${preshape_deg} > 0"``, ``"${a > 0}"`` or ``"a > 0"`` alike.

    Each ``${x}`` reads as ``(x)``, column for column, so messages point into the user's text.
    """
    spans = [(start, end) for start, end, _ in find_placeholders(text, where)]
    chars = list(text)
    for start, end in spans:
        chars[start : start + 2], chars[end - 1] = [" ", "("], ")"
    source = "".join(chars)
    expr = Expression(text, where, parse_node(source, 0, len(source), where, text))
    if expr.kind != "bool":
        reason = "expected a condition such as 'x > 0', not a number"
        raise ExpressionError(where, text, _first_visible(text), reason)
    return expr


# --- derived measures -----------------------------------------------------------------------


def evaluation_order(
    exprs: Mapping[str, Expression], base: Collection[str], where_of: Callable[[str], str]
) -> list[str]:
    """The derived names in an order where each comes after those it reads.

    Declaration order is kept where the dependencies allow. Unknown names (neither ``base`` nor
    derived), a derived name that is also a base name, and cycles are refused, located at
    ``where_of(name)``.
    """
    for name, expr in exprs.items():
        if name in base:
            raise ConfigError(
                f"{where_of(name)}: '{name}' is both derived and a measure or parameter"
            )
        check_names(expr, [*base, *exprs], where_of(name))
    order: list[str] = []
    for name in exprs:
        _visit(name, exprs, where_of, [], order)
    return order


def _visit(
    name: str,
    exprs: Mapping[str, Expression],
    where_of: Callable[[str], str],
    path: list[str],
    order: list[str],
) -> None:
    """Depth first: append ``name`` after what it reads; ``path`` is the chain being followed."""
    if name in order:
        return
    if name in path:
        _refuse_cycle(path[path.index(name) :], exprs, where_of)
    expr = exprs[name]
    for dep in sorted(expr.names() & exprs.keys(), key=expr.column_of):
        _visit(dep, exprs, where_of, [*path, name], order)
    order.append(name)


def _refuse_cycle(
    cycle: list[str], exprs: Mapping[str, Expression], where_of: Callable[[str], str]
) -> None:
    first, second = cycle[0], (cycle[1:] or cycle)[0]
    expr = exprs[first]
    chain = " -> ".join([*cycle, first])
    raise ExpressionError(
        where_of(first),
        expr.text,
        expr.column_of(second),
        f"derived measures form a cycle: {chain}",
    )
