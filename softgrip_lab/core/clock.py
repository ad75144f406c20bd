"""Clocks for the tick loop: a simulated clock that jumps, and a real-time clock with deadlines."""

from __future__ import annotations

import time
from collections.abc import Callable


class SimClock:
    """Simulated time: ``sleep_until`` jumps at once and lets listeners (the sim world) catch up.

    Deterministic and as fast as the listeners compute; lateness is always zero.
    """

    def __init__(self) -> None:
        self._t = 0.0
        self._listeners: list[Callable[[float], None]] = []

    def subscribe(self, listener: Callable[[float], None]) -> None:
        """Call ``listener(t)`` whenever simulated time advances to ``t``."""
        self._listeners.append(listener)

    def start(self) -> None:
        """Nothing to do: simulated time starts at 0 and only moves when told."""

    def now(self) -> float:
        """Simulated seconds since the start of the trial."""
        return self._t

    def sleep_until(self, t_s: float) -> float:
        """Advance simulated time to ``t_s`` (never backwards) and return 0 lateness."""
        if t_s > self._t:
            self._t = t_s
            for listener in self._listeners:
                listener(t_s)
        return 0.0


class RealTimeClock:
    """Wall-clock time on ``time.monotonic``: absolute deadlines, so lateness never accumulates.

    Listeners are called after each wake-up with the deadline reached, so a simulated world can
    run in real time (rehearsals, hardware-in-the-loop with emulated devices).
    """

    def __init__(self, spin_s: float = 0.0005) -> None:
        self._t0 = time.monotonic()
        self._spin_s = spin_s
        self._listeners: list[Callable[[float], None]] = []

    def subscribe(self, listener: Callable[[float], None]) -> None:
        """Call ``listener(t)`` after every wake-up at deadline ``t``."""
        self._listeners.append(listener)

    def start(self) -> None:
        """Make now time 0: the first tick's deadline counts from here, not from device setup."""
        self._t0 = time.monotonic()

    def now(self) -> float:
        """Seconds since the clock was created."""
        return time.monotonic() - self._t0

    def sleep_until(self, t_s: float) -> float:
        """Sleep to the absolute deadline ``t_s``; busy-wait the last ``spin_s`` for precision."""
        deadline = self._t0 + t_s
        remaining = deadline - time.monotonic()
        if remaining > self._spin_s:
            time.sleep(remaining - self._spin_s)
        while time.monotonic() < deadline:
            pass
        lateness = max(0.0, time.monotonic() - deadline)
        for listener in self._listeners:
            listener(t_s)
        return lateness
