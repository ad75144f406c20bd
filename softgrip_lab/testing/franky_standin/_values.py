"""franky's value types and exceptions, as far as the stand-in needs them (see ``__init__``)."""

from __future__ import annotations

import builtins
import math
from collections.abc import Sequence
from enum import Enum
from typing import Any

Vec3 = tuple[float, float, float]


class Exception(builtins.Exception):  # noqa: A001 - franky's own name
    """``franky.Exception``: base of libfranka's exceptions (franky 2.0 binds the tree)."""


class ControlException(Exception):
    """``franky.ControlException``: libfranka's error during a motion (reflex, limit, ...)."""


class CommandException(Exception):
    """``franky.CommandException``: libfranka refused a command."""


class NetworkException(Exception):
    """``franky.NetworkException``: the connection to the arm failed."""


class InvalidMotionTypeException(builtins.Exception):
    """``franky.InvalidMotionTypeException``: the control signal type changed mid-motion."""


class MotionReuseException(builtins.Exception):
    """``franky.MotionReuseException`` (2.0): a motion object was started twice."""


class Duration:
    """``franky.Duration``: a whole number of milliseconds (``Duration(1000)`` is 1 s)."""

    def __init__(self, msec: int = 0) -> None:
        if not isinstance(msec, int) or msec < 0:  # the binding takes a uint64_t only
            raise TypeError(f"Duration(): incompatible argument {msec!r} (an int of ms >= 0)")
        self._ms = msec

    def to_sec(self) -> float:
        """Seconds."""
        return self._ms / 1000.0

    def to_msec(self) -> int:
        """Milliseconds."""
        return self._ms

    def __repr__(self) -> str:
        return f"Duration({self._ms})"


class RelativeDynamicsFactor:
    """``franky.RelativeDynamicsFactor``: fractions of the velocity, acceleration, jerk limits."""

    def __init__(
        self, velocity: float = 1.0, acceleration: float | None = None, jerk: float | None = None
    ) -> None:
        values = (
            velocity,
            velocity if acceleration is None else acceleration,
            velocity if jerk is None else jerk,
        )
        if not all(0.0 < v <= 1.0 for v in values):
            raise ValueError(f"RelativeDynamicsFactor: {values} must lie in (0, 1]")
        self.velocity, self.acceleration, self.jerk = values

    @staticmethod
    def of(value: Any) -> RelativeDynamicsFactor:
        """The binding's implicit conversion from a float."""
        return value if isinstance(value, RelativeDynamicsFactor) else RelativeDynamicsFactor(value)

    def __mul__(self, other: RelativeDynamicsFactor) -> RelativeDynamicsFactor:
        """Factors on different layers multiply (docs: Executing Motions)."""
        return RelativeDynamicsFactor(
            self.velocity * other.velocity,
            self.acceleration * other.acceleration,
            self.jerk * other.jerk,
        )


class DynamicsLimit:
    """``franky.DoubleDynamicsLimit``: a limit with ``get``, ``set`` and its ``max``."""

    def __init__(self, maximum: float, desc: str) -> None:
        self.max, self.desc, self._value = maximum, desc, maximum

    def get(self) -> float:
        """The limit in force."""
        return self._value

    def set(self, value: float) -> None:
        """Set the limit (0 < value <= max)."""
        if not 0.0 < value <= self.max:
            raise ValueError(f"{self.desc}: {value} must lie in (0, {self.max}]")
        self._value = float(value)


class ReferenceType(Enum):
    """``franky.ReferenceType``: a target is absolute or relative to the present pose."""

    Absolute = 0
    Relative = 1


def _vec3(values: Sequence[float]) -> Vec3:
    if len(values) != 3:
        raise TypeError(f"expected 3 values, got {len(values)}")
    return (float(values[0]), float(values[1]), float(values[2]))


class Twist:
    """``franky.Twist``: linear (m/s) and angular (rad/s) velocity, base frame."""

    def __init__(
        self,
        linear_velocity: Sequence[float] = (0.0, 0.0, 0.0),
        angular_velocity: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> None:
        self.linear, self.angular = _vec3(linear_velocity), _vec3(angular_velocity)


def quat_rotate(q: tuple[float, float, float, float], v: Vec3) -> Vec3:
    """Rotate ``v`` by the unit quaternion ``q`` = (x, y, z, w), Eigen's coefficient order."""
    x, y, z, w = q
    tx, ty, tz = 2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])
    return (
        v[0] + w * tx + y * tz - z * ty,
        v[1] + w * ty + z * tx - x * tz,
        v[2] + w * tz + x * ty - y * tx,
    )


class Affine:
    """``franky.Affine(translation, quaternion)``: a pose; ``a * b`` applies ``b`` in ``a``'s
    frame."""

    def __init__(
        self,
        translation: Sequence[float] = (0.0, 0.0, 0.0),
        quaternion: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
    ) -> None:
        norm = math.sqrt(sum(c * c for c in quaternion))
        self.translation = _vec3(translation)
        self.quaternion = tuple(float(c) / norm for c in quaternion)

    def __mul__(self, other: Affine) -> Affine:
        moved = quat_rotate(self.quaternion, other.translation)  # type: ignore[arg-type]
        x1, y1, z1, w1 = self.quaternion
        x2, y2, z2, w2 = other.quaternion
        q = (
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        )
        return Affine([a + b for a, b in zip(self.translation, moved)], q)
