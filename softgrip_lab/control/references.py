"""Bending reference signals R(t) in degrees, evaluated at tick times t (s).

Every reference answers three questions at a time t: its ``value``, whether it is ``rising``
(slope > 0 at t, which gates contact detection) and whether it is ``finished`` (constant from t on).
Before its start time ``t0_s`` a reference holds its initial value and is not rising.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable


@runtime_checkable
class Reference(Protocol):
    """What the finger controller needs from a reference signal."""

    def value(self, t: float) -> float:
        """Reference bending at time t (deg)."""
        ...

    def rising(self, t: float) -> bool:
        """True when the slope at time t is positive."""
        ...

    def finished(self, t: float) -> bool:
        """True when the reference stays constant from time t on."""
        ...


def _require_finite(**values: float) -> None:
    """Raise ValueError naming the first non-finite argument."""
    for name, v in values.items():
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {v!r}")


@dataclass(frozen=True, slots=True)
class Hold:
    """A constant reference; it is finished from the start."""

    value_deg: float

    def __post_init__(self) -> None:
        _require_finite(value_deg=self.value_deg)

    def value(self, t: float) -> float:
        """The constant value (deg)."""
        return self.value_deg

    def rising(self, t: float) -> bool:
        """Never rising."""
        return False

    def finished(self, t: float) -> bool:
        """Always finished: the value never changes."""
        return True


@dataclass(frozen=True, slots=True)
class Ramp:
    """start_deg + slope_deg_s (t - t0_s), saturating at to_deg if set (a lower bound if slope < 0).

    With ``to_deg`` None the ramp never finishes. ``to_deg`` must lie on the side of
    ``start_deg`` the slope moves towards (a ramp that would jump is refused).
    """

    start_deg: float
    slope_deg_s: float
    t0_s: float = 0.0
    to_deg: float | None = None

    def __post_init__(self) -> None:
        _require_finite(start_deg=self.start_deg, slope_deg_s=self.slope_deg_s, t0_s=self.t0_s)
        if self.to_deg is None:
            return
        _require_finite(to_deg=self.to_deg)
        delta = self.to_deg - self.start_deg
        if delta * self.slope_deg_s < 0 or (self.slope_deg_s == 0 and delta != 0):
            raise ValueError(
                f"Ramp from {self.start_deg} deg with slope {self.slope_deg_s} deg/s "
                f"never reaches to_deg={self.to_deg} deg"
            )

    @classmethod
    def toward(
        cls, start_deg: float, speed_deg_s: float, t0_s: float, to_deg: float | None
    ) -> Ramp:
        """A ramp at ``speed_deg_s`` from ``start_deg`` toward ``to_deg``: rising when the target
        lies above the start (or there is none), falling when it lies below."""
        falling = to_deg is not None and to_deg < start_deg
        return cls(start_deg, -abs(speed_deg_s) if falling else abs(speed_deg_s), t0_s, to_deg)

    def value(self, t: float) -> float:
        """Ramp value at t (deg), saturated at to_deg."""
        v = self.start_deg + self.slope_deg_s * max(t - self.t0_s, 0.0)
        if self.to_deg is None:
            return v
        if self.slope_deg_s >= 0:
            return min(v, self.to_deg)
        return max(v, self.to_deg)

    def finished(self, t: float) -> bool:
        """True once the ramp has saturated at to_deg."""
        return self.to_deg is not None and t >= self.t0_s and self.value(t) == self.to_deg

    def rising(self, t: float) -> bool:
        """True while a positive-slope ramp is running and not yet saturated."""
        return self.slope_deg_s > 0 and t >= self.t0_s and not self.finished(t)


@dataclass(frozen=True, slots=True)
class Triangle:
    """From base up to base+amplitude at period/2, back to base at period; ``cycles`` times.

    After the last cycle it holds ``base_deg`` and is finished.
    """

    base_deg: float
    amplitude_deg: float
    period_s: float
    cycles: int = 1
    t0_s: float = 0.0

    def __post_init__(self) -> None:
        _require_finite(base_deg=self.base_deg, amplitude_deg=self.amplitude_deg, t0_s=self.t0_s)
        if not (math.isfinite(self.period_s) and self.period_s > 0):
            raise ValueError(f"period_s must be > 0, got {self.period_s!r}")
        if isinstance(self.cycles, bool) or not isinstance(self.cycles, int) or self.cycles < 0:
            raise ValueError(f"cycles must be a non-negative integer, got {self.cycles!r}")

    def _phase(self, t: float) -> float | None:
        """Time into the current cycle (s), or None outside the active cycles."""
        if t < self.t0_s or self.finished(t):
            return None
        return (t - self.t0_s) % self.period_s

    def value(self, t: float) -> float:
        """Triangle value at t (deg)."""
        p = self._phase(t)
        if p is None:
            return self.base_deg
        half = self.period_s / 2.0
        frac = p / half if p < half else (self.period_s - p) / half
        return self.base_deg + self.amplitude_deg * frac

    def rising(self, t: float) -> bool:
        """True on the half-cycles whose slope is positive."""
        p = self._phase(t)
        if p is None or self.amplitude_deg == 0:
            return False
        first_half = p < self.period_s / 2.0
        return first_half == (self.amplitude_deg > 0)

    def finished(self, t: float) -> bool:
        """True after the last cycle."""
        return t >= self.t0_s + self.cycles * self.period_s
