"""The device interfaces steps and the engine use; drivers and the simulated rig implement them.

Every interface is a small :class:`typing.Protocol`, so a driver needs no base class: the simulated
rig (``softgrip_lab.sim``) and the hardware drivers sit side by side behind the same methods.
Fingers are named ``"F1"`` and ``"F2"``.
Units: degrees, percent duty, newtons, millimetres, seconds.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable


@dataclass(frozen=True, slots=True)
class Wrench:
    """Force (N) and torque (N m) on the object in the load cell's frame (the paper's measurement
    frame, rotated 180 deg about Z from the rig frame), with its sample time (s)."""

    fx: float = 0.0
    fy: float = 0.0
    fz: float = 0.0
    tx: float = 0.0
    ty: float = 0.0
    tz: float = 0.0
    t_s: float = 0.0


@runtime_checkable
class BendingSensor(Protocol):
    """Bending measurement y per finger (deg); ``None`` where no valid measurement exists."""

    def read_bending(self) -> Mapping[str, float | None]:
        """The newest bending of every finger, in degrees."""
        ...

    def close(self) -> None:
        """Release the sensor (camera, port)."""
        ...


@runtime_checkable
class Valves(Protocol):
    """The proportional valves that inflate the fingers, one channel per finger."""

    def set_duty(self, duty_pct: Mapping[str, float]) -> None:
        """Command a PWM duty (0..100 %) per finger."""
        ...

    def vent(self) -> None:
        """Command 0 % duty on every channel. Must be safe to call at any time, repeatedly."""
        ...

    def close(self) -> None:
        """Vent and release the board."""
        ...


@runtime_checkable
class LoadCell(Protocol):
    """A six-axis force/torque sensor under (or carrying) the object."""

    def read_wrench(self) -> Wrench:
        """The newest wrench on the object."""
        ...

    def close(self) -> None:
        """Stop streaming and release the sensor."""
        ...


@runtime_checkable
class Arm(Protocol):
    """A robot arm that can carry the object (pull-out tests)."""

    def start_move(self, axis: str, speed_mm_s: float, distance_mm: float) -> None:
        """Start a straight move along ``axis`` ("+X", "-Y", ...); returns at once."""
        ...

    def is_moving(self) -> bool:
        """True while the last move has not finished."""
        ...

    def stop(self) -> None:
        """Stop any motion at once."""
        ...

    def position_mm(self) -> tuple[float, float, float]:
        """The end effector's position (mm) relative to where the trial started."""
        ...

    def close(self) -> None:
        """Stop and release the arm."""
        ...


@runtime_checkable
class Clock(Protocol):
    """Time source of the tick loop: simulated (jumps) or real time (sleeps)."""

    def now(self) -> float:
        """Seconds since the clock started."""
        ...

    def sleep_until(self, t_s: float) -> float:
        """Block until ``t_s``; returns the lateness (s, >= 0) at wake-up."""
        ...

    def start(self) -> None:
        """Start counting trial time from now (called right before the first tick)."""
        ...


class TrialSink(Protocol):
    """Where a trial's tick loop writes: one sample row per tick, and events.

    ``data.writer.TrialWriter`` streams them to disk, ``data.memory.MemoryTrialWriter`` keeps
    them (``sglab plan``); one that also has ``append_forces(block)`` gets the load-cell samples.
    """

    def append(self, row: Sequence[Any]) -> None:
        """One sample row, values in the samples.csv column order."""
        ...

    def event(self, kind: str, t_s: float, /, **data: Any) -> None:
        """One event at trial time ``t_s`` (an events.jsonl line)."""
        ...
