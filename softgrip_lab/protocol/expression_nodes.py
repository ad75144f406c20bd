"""The frozen tree of a parsed expression, the whitelisted functions, and evaluation.

Evaluation never raises on the values: an operation without a real result gives NaN (division
by zero, ``log`` of a non-positive, ``sqrt`` of a negative, a negative base to a fractional
power, ``0 ** -1``), an overflow gives an infinity (as IEEE arithmetic does for ``*``), and NaN
goes through every operation, ``min`` and ``max`` included. A measure that cannot be computed
is then empty with a reason; it does not crash a run. Comparisons follow IEEE: any comparison
with NaN is false except ``!=``.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar

Value = float | bool
Values = Mapping[str, float | None]


def _div(a: float, b: float) -> float:
    return math.nan if b == 0 else a / b


def _pow(a: float, b: float) -> float:
    if math.isnan(a) or math.isnan(b):  # IEEE has nan ** 0 == 1: an empty input stays empty
        return math.nan
    try:
        return math.pow(a, b)
    except ValueError:  # negative base, fractional exponent; or 0 to a negative power
        return math.nan
    except OverflowError:  # negative only for a negative base to an odd integer power
        odd = b == math.floor(b) and math.fmod(b, 2) != 0
        return -math.inf if a < 0 and odd else math.inf


def _log(args: Sequence[float]) -> float:
    return math.log(args[0]) if args[0] > 0 else math.nan


def _sqrt(args: Sequence[float]) -> float:
    return math.sqrt(args[0]) if args[0] >= 0 else math.nan


def _exp(args: Sequence[float]) -> float:
    try:
        return math.exp(args[0])
    except OverflowError:
        return math.inf


def _extreme(pick: Callable[[Sequence[float]], float]) -> Callable[[Sequence[float]], float]:
    # Python's min/max answer depends on where a NaN sits; an empty input makes it empty here.
    return lambda args: math.nan if any(math.isnan(a) for a in args) else pick(args)


@dataclass(frozen=True)
class Function:
    """A whitelisted function: its arity (``high`` None: no upper bound) and its body."""

    arity: tuple[int, int | None]
    body: Callable[[Sequence[float]], float]


FUNCTIONS: dict[str, Function] = {
    "abs": Function((1, 1), lambda args: math.fabs(args[0])),
    "min": Function((1, None), _extreme(min)),
    "max": Function((1, None), _extreme(max)),
    "sqrt": Function((1, 1), _sqrt),
    "log": Function((1, 1), _log),
    "exp": Function((1, 1), _exp),
}

_ARITHMETIC: dict[str, Callable[[float, float], float]] = {
    "+": operator.add,
    "-": operator.sub,
    "*": operator.mul,
    "/": _div,
    "**": _pow,
}
_COMPARISONS: dict[str, Callable[[float, float], bool]] = {
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
    "==": operator.eq,
    "!=": operator.ne,
}


@dataclass(frozen=True)
class Num:
    """A number literal (always a float)."""

    value: float
    pos: int
    kind: ClassVar[str] = "number"

    def children(self) -> tuple[Node, ...]:
        return ()

    def eval(self, values: Values) -> Value:
        return self.value


@dataclass(frozen=True)
class Name:
    """A parameter or measure name; an empty value (None) reads as NaN."""

    id: str
    pos: int
    kind: ClassVar[str] = "number"

    def children(self) -> tuple[Node, ...]:
        return ()

    def eval(self, values: Values) -> Value:
        value = values[self.id]
        return math.nan if value is None else float(value)


@dataclass(frozen=True)
class Unary:
    """``-x`` or ``+x``."""

    op: str
    operand: Node
    pos: int
    kind: ClassVar[str] = "number"

    def children(self) -> tuple[Node, ...]:
        return (self.operand,)

    def eval(self, values: Values) -> Value:
        value = float(self.operand.eval(values))
        return -value if self.op == "-" else value


@dataclass(frozen=True)
class Binary:
    """``left OP right`` for one of ``+ - * / **``."""

    op: str
    left: Node
    right: Node
    pos: int
    kind: ClassVar[str] = "number"

    def children(self) -> tuple[Node, ...]:
        return (self.left, self.right)

    def eval(self, values: Values) -> Value:
        left, right = float(self.left.eval(values)), float(self.right.eval(values))
        return _ARITHMETIC[self.op](left, right)


@dataclass(frozen=True)
class Call:
    """A call to one of :data:`FUNCTIONS`, its arity checked by the parser."""

    func: str
    args: tuple[Node, ...]
    pos: int
    kind: ClassVar[str] = "number"

    def children(self) -> tuple[Node, ...]:
        return self.args

    def eval(self, values: Values) -> Value:
        return FUNCTIONS[self.func].body([float(arg.eval(values)) for arg in self.args])


@dataclass(frozen=True)
class Compare:
    """``a < b`` or a chain ``a < b <= c`` (``a < b and b <= c``, each operand evaluated once)."""

    ops: tuple[str, ...]
    operands: tuple[Node, ...]
    pos: int
    kind: ClassVar[str] = "bool"

    def children(self) -> tuple[Node, ...]:
        return self.operands

    def eval(self, values: Values) -> Value:
        left = float(self.operands[0].eval(values))
        for op, node in zip(self.ops, self.operands[1:]):
            right = float(node.eval(values))
            if not _COMPARISONS[op](left, right):
                return False
            left = right
        return True


@dataclass(frozen=True)
class Logic:
    """``a and b and ...`` or ``a or b or ...`` over conditions, short-circuited."""

    op: str
    operands: tuple[Node, ...]
    pos: int
    kind: ClassVar[str] = "bool"

    def children(self) -> tuple[Node, ...]:
        return self.operands

    def eval(self, values: Values) -> Value:
        results = (bool(node.eval(values)) for node in self.operands)
        return all(results) if self.op == "and" else any(results)


@dataclass(frozen=True)
class Not:
    """``not a`` over a condition."""

    operand: Node
    pos: int
    kind: ClassVar[str] = "bool"

    def children(self) -> tuple[Node, ...]:
        return (self.operand,)

    def eval(self, values: Values) -> Value:
        return not self.operand.eval(values)


Node = Num | Name | Unary | Binary | Call | Compare | Logic | Not


def walk(node: Node) -> Iterator[Node]:
    """``node`` and every node below it, depth first, left to right."""
    yield node
    for child in node.children():
        yield from walk(child)
