"""The finger plant: the paper's 2nd-order ARX model from effective duty to free bending."""

from __future__ import annotations

from softgrip_lab.sim.params import SimFingerParams


def effective_duty(duty_pct: float, dead_zone_pct: float) -> float:
    """Duty beyond the valve's dead zone (%): what actually inflates the finger."""
    return max(0.0, duty_pct - dead_zone_pct)


class ArxPlant:
    """y[k+1] = -a1 y[k] - a2 y[k-1] + b1 u[k] + b2 u[k-1], u the effective duty; starts at rest.

    ``y`` is the free bending (marker angle, deg): what the finger would do without an obstacle.
    """

    def __init__(self, p: SimFingerParams) -> None:
        self._a1, self._a2, self._b1, self._b2 = p.a1, p.a2, p.b1, p.b2
        self._dead_zone = p.dead_zone_pct
        self._y = 0.0
        self._y_prev = 0.0
        self._u_prev = 0.0

    @property
    def y(self) -> float:
        """The current free bending (deg)."""
        return self._y

    def step(self, duty_pct: float) -> float:
        """Advance one sample with ``duty_pct`` held over it; returns the new free bending."""
        u = effective_duty(duty_pct, self._dead_zone)
        y_next = (
            -self._a1 * self._y - self._a2 * self._y_prev + self._b1 * u + self._b2 * self._u_prev
        )
        self._y_prev, self._y, self._u_prev = self._y, y_next, u
        return y_next
