"""``franky.Measure`` and ``franky.Condition``: expressions on the robot state (docs: Reactions)."""

from __future__ import annotations

import operator
from collections.abc import Callable
from typing import Any

# What a measure reads: (robot_state, rel_time_s, abs_time_s) -> value
Env = tuple[Any, float, float]


def _lift(value: Any) -> Measure:
    return value if isinstance(value, Measure) else Measure(lambda env: float(value), repr(value))


def _arith(
    op: Callable[[float, float], float], sym: str, swap: bool = False
) -> Callable[[Measure, Any], Measure]:
    def method(self: Measure, other: Any) -> Measure:
        return self._op(other, op, sym, swap)

    return method


def _compare(op: Callable[[float, float], bool], sym: str) -> Callable[[Measure, Any], Condition]:
    def method(self: Measure, other: Any) -> Condition:
        return self._cmp(other, op, sym)

    return method


class Measure:
    """A value of the robot state; arithmetic gives measures, comparisons give conditions."""

    def __init__(self, func: Callable[[Env], float], text: str) -> None:
        self._func, self._text = func, text

    def __call__(self, env: Env) -> float:
        return self._func(env)

    def __repr__(self) -> str:
        return self._text

    def _op(
        self, other: Any, op: Callable[[float, float], float], sym: str, swap: bool = False
    ) -> Measure:
        a, b = (_lift(other), self) if swap else (self, _lift(other))
        return Measure(lambda env: op(a(env), b(env)), f"({a!r}) {sym} ({b!r})")

    def _cmp(self, other: Any, op: Callable[[float, float], bool], sym: str) -> Condition:
        b = _lift(other)
        return Condition(lambda env: op(self(env), b(env)), f"{self!r} {sym} {b!r}")

    def __neg__(self) -> Measure:
        return Measure(lambda env: -self(env), f"-({self!r})")

    __add__, __radd__ = _arith(operator.add, "+"), _arith(operator.add, "+", True)
    __sub__, __rsub__ = _arith(operator.sub, "-"), _arith(operator.sub, "-", True)
    __mul__, __rmul__ = _arith(operator.mul, "*"), _arith(operator.mul, "*", True)
    __truediv__ = _arith(operator.truediv, "/")
    __rtruediv__ = _arith(operator.truediv, "/", True)
    __pow__, __rpow__ = _arith(operator.pow, "^"), _arith(operator.pow, "^", True)
    # Comparisons give conditions, not bools, as franky's do
    __gt__ = _compare(operator.gt, ">")  # type: ignore[assignment]
    __ge__ = _compare(operator.ge, ">=")  # type: ignore[assignment]
    __lt__ = _compare(operator.lt, "<")  # type: ignore[assignment]
    __le__ = _compare(operator.le, "<=")  # type: ignore[assignment]

    # The documented measures, class attributes as in franky (``Measure.FORCE_X``)
    FORCE_X: Measure
    FORCE_Y: Measure
    FORCE_Z: Measure
    REL_TIME: Measure
    ABS_TIME: Measure


Measure.FORCE_X = Measure(lambda env: env[0].O_F_ext_hat_K[0], "F_x")
Measure.FORCE_Y = Measure(lambda env: env[0].O_F_ext_hat_K[1], "F_y")
Measure.FORCE_Z = Measure(lambda env: env[0].O_F_ext_hat_K[2], "F_z")
Measure.REL_TIME = Measure(lambda env: env[1], "t_rel")
Measure.ABS_TIME = Measure(lambda env: env[2], "t_abs")


class Condition:
    """A truth value of the robot state; supports ``~``, ``&`` and ``|``; a bool converts."""

    def __init__(self, func: Callable[[Env], bool] | bool, text: str | None = None) -> None:
        if isinstance(func, bool):
            value = func
            func, text = (lambda env: value), str(value).lower()
        self._func, self._text = func, text or "condition"

    def __call__(self, env: Env) -> bool:
        return bool(self._func(env))

    def __repr__(self) -> str:
        return self._text

    @staticmethod
    def of(value: Any) -> Condition:
        """The binding's implicit conversion from a bool."""
        return value if isinstance(value, Condition) else Condition(bool(value))

    def __invert__(self) -> Condition:
        return Condition(lambda env: not self(env), f"!({self!r})")

    def __and__(self, other: Any) -> Condition:
        o = Condition.of(other)
        return Condition(lambda env: self(env) and o(env), f"({self!r}) && ({o!r})")

    def __or__(self, other: Any) -> Condition:
        o = Condition.of(other)
        return Condition(lambda env: self(env) or o(env), f"({self!r}) || ({o!r})")

    __rand__, __ror__ = __and__, __or__
