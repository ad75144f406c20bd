"""Twin devices that break a limit only while a trial runs, for the run-time limit tests.

Each wraps a simulated device and does what a faulty real one would (a sensor that reads high,
an arm that runs away), so the protocol validates and only the tick loop can see the limit go.
Importing this module registers them as drivers (``standin_*``), the way a lab's driver plugs in.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from softgrip_lab.devices.driver_registry import register_driver
from softgrip_lab.sim.drivers import SimArm, SimBending, SimValves
from softgrip_lab.sim.env import SimEnv

BOARDS: list[RecordingValves] = []
"""Every recording board made since the last :func:`clear`, oldest first."""


class RecordingValves(SimValves):
    """Simulated valves that remember every command: ``("duty", {...})`` or ``("vent", {})``."""

    def __init__(self, world: Any) -> None:
        super().__init__(world)
        self.world = world
        self.commands: list[tuple[str, dict[str, float]]] = []
        BOARDS.append(self)

    def set_duty(self, duty_pct: Mapping[str, float]) -> None:
        """Command duties and record them."""
        super().set_duty(duty_pct)
        self.commands.append(("duty", dict(duty_pct)))

    def vent(self) -> None:
        """Vent and record it, with the duties the twin's plant holds afterwards."""
        super().vent()
        self.commands.append(("vent", dict(self.world.duty())))

    @property
    def vented_last(self) -> bool:
        """True when the last command was a vent that left every duty at 0."""
        return (
            bool(self.commands)
            and self.commands[-1][0] == "vent"
            and all(d == 0.0 for d in self.commands[-1][1].values())
        )


class HighBending(SimBending):
    """A bending sensor that reads ``offset_deg`` high from ``at_s`` on (a marker knocked)."""

    def __init__(self, world: Any, offset_deg: float, at_s: float) -> None:
        super().__init__(world)
        self.offset_deg, self.at_s = offset_deg, at_s

    def read_bending(self) -> Mapping[str, float | None]:
        """The twin's bending, ``offset_deg`` more once the trial time reaches ``at_s``."""
        values = super().read_bending()
        if self._world.t_s + 1e-9 < self.at_s:
            return values
        return {f: None if y is None else y + self.offset_deg for f, y in values.items()}


class RunawayArm(SimArm):
    """An arm that moves ``speed_factor`` times as fast and ``distance_factor`` times as far
    as it is told (wrong units in a driver, a runaway controller)."""

    def __init__(self, world: Any, speed_factor: float, distance_factor: float) -> None:
        super().__init__(world)
        self.speed_factor, self.distance_factor = speed_factor, distance_factor

    def start_move(self, axis: str, speed_mm_s: float, distance_mm: float) -> None:
        """Start the move the arm makes instead of the one commanded."""
        super().start_move(axis, speed_mm_s * self.speed_factor, distance_mm * self.distance_factor)


def clear() -> None:
    """Forget the boards recorded so far."""
    BOARDS.clear()


@register_driver("valves", "standin_recording")
def _valves(spec: dict[str, Any], env: SimEnv) -> RecordingValves:
    return RecordingValves(env.world())


@register_driver("bending", "standin_high")
def _bending(spec: dict[str, Any], env: SimEnv) -> HighBending:
    return HighBending(env.world(), float(spec["offset_deg"]), float(spec.get("at_s", 0.0)))


@register_driver("arm", "standin_runaway")
def _arm(spec: dict[str, Any], env: SimEnv) -> RunawayArm:
    return RunawayArm(
        env.world(), float(spec.get("speed_factor", 1.0)), float(spec.get("distance_factor", 1.0))
    )
