"""``franky.Measure`` and ``franky.Condition``: expressions on the robot state (docs: Reactions)."""

from __future__ import annotations

import operator
from collections.abc import Callable
from typing import Any

# What a measure reads: (robot_state, rel_time_s, abs_time_s) -> value
Env = tuple[Any, float, float]


def _lift(value: Any) -> Measure:
    return value if isinstance(value, Measure) else Measure(lambda env: float(value), repr(value))


class Measure:
    """A value of the robot state; arithmetic gives measures, comparisons give conditions."""

    def __init__(self, func: Callable[[Env], float], text: str) -> None:
        self._func, self._text = func, text

    def __call__(self, env: Env) -> float:
        return self._func(env)

    def __repr__(self) -> str:
        return self._text

    def _op(self, other: Any, op: Callable[[float, float], float], sym: str,
            swap: bool = False) -> Measure:
        a, b = (_lift(other), self) if swap else (self, _lift(other))
        return Measure(lambda env: op(a(env), b(env)), f"({a!r}) {sym} ({b!r})")

    def _cmp(self, other: Any, op: Callable[[float, float], bool], sym: str) -> Condition:
        b = _lift(other)
        return Condition(lambda env: op(self(env), b(env)), f"{self!r} {sym} {b!r}")

    def __add__(self, o: Any) -> Measure: return self._op(o, operator.add, "+")
    def __radd__(self, o: Any) -> Measure: return self._op(o, operator.add, "+", True)
    def __sub__(self, o: Any) -> Measure: return self._op(o, operator.sub, "-")
    def __rsub__(self, o: Any) -> Measure: return self._op(o, operator.sub, "-", True)
    def __mul__(self, o: Any) -> Measure: return self._op(o, operator.mul, "*")
    def __rmul__(self, o: Any) -> Measure: return self._op(o, operator.mul, "*", True)
    def __truediv__(self, o: Any) -> Measure: return self._op(o, operator.truediv, "/")
    def __rtruediv__(self, o: Any) -> Measure: return self._op(o, operator.truediv, "/", True)
    def __pow__(self, o: Any) -> Measure: return self._op(o, operator.pow, "^")
    def __rpow__(self, o: Any) -> Measure: return self._op(o, operator.pow, "^", True)
    def __neg__(self) -> Measure: return Measure(lambda env: -self(env), f"-({self!r})")
    def __gt__(self, o: Any) -> Condition: return self._cmp(o, operator.gt, ">")  # type: ignore[override]
    def __ge__(self, o: Any) -> Condition: return self._cmp(o, operator.ge, ">=")  # type: ignore[override]
    def __lt__(self, o: Any) -> Condition: return self._cmp(o, operator.lt, "<")  # type: ignore[override]
    def __le__(self, o: Any) -> Condition: return self._cmp(o, operator.le, "<=")  # type: ignore[override]

    # The documented measures, as properties of the class (``Measure.FORCE_X``)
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
