"""Injecting a trial's faults: the devices that can show them, and the injector on the clock.

A fault's target is the device itself when it takes faults (the twin's devices), else the
emulator a resolver handed to the rig's assembly finds behind a real driver
(:class:`softgrip_lab.testing.hil.HilBench`).
The injector is a clock listener: on each tick it ends the faults that are over and starts the
ones due, and writes each start and end as a ``fault`` event.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.rig.fault_schedule import ROLE, Fault

_EPS_S = 1e-9  # tick times are k * Ts rounded to 1e-9 s


@runtime_checkable
class FaultTarget(Protocol):
    """A device (simulated, or an emulator behind a real driver) that can show a fault."""

    def start_fault(self, fault: str, finger: str | None) -> None:
        """Start showing ``fault`` now (``finger``: the camera's markers_lost only)."""
        ...

    def end_fault(self, fault: str) -> None:
        """Stop showing ``fault`` (what latches, such as a tripped watchdog, stays latched)."""
        ...


FaultResolver = Callable[[str, Mapping[str, Any]], FaultTarget | None]
"""An emulator bench's: given a role and its rig-file device entry, the fault target of the
emulator that entry points at, else None (see :class:`softgrip_lab.testing.hil.HilBench`)."""
EventLog = Callable[..., None]


@dataclass
class _Armed:
    """One scheduled fault, its target, and whether it is pending, active or over."""

    fault: Fault
    target: FaultTarget
    state: str = "pending"


class FaultInjector:
    """Starts and ends a trial's faults on the clock's ticks (a clock listener)."""

    def __init__(self, armed: list[_Armed]) -> None:
        self._armed = armed
        self._log: EventLog | None = None
        self._backlog: list[tuple[float, dict[str, Any]]] = []

    def attach_log(self, log: EventLog) -> None:
        """Write ``fault`` events with ``log(kind, t_s, **data)`` (and those already due)."""
        self._log = log
        for t_s, data in self._backlog:
            log("fault", t_s, **data)
        self._backlog.clear()

    def update(self, t_s: float) -> None:
        """At tick time ``t_s``: end the faults that are over, then start the ones due."""
        for a in self._armed:  # ends first: a fault shorter than a tick still lasts one tick
            if a.state == "active" and t_s >= a.fault.end_s - _EPS_S:
                a.target.end_fault(a.fault.fault)
                a.state = "over"
                self._event(t_s, a, "end")
        for a in self._armed:
            if a.state == "pending" and t_s >= a.fault.at_s - _EPS_S:
                a.target.start_fault(a.fault.fault, getattr(a.fault, "finger", None))
                a.state = "active"
                self._event(t_s, a, "start")

    def close(self) -> None:
        """End every active fault (the trial is over; emulators serve the next one clean)."""
        for a in self._armed:
            if a.state == "active":
                a.target.end_fault(a.fault.fault)
                a.state = "over"

    def _event(self, t_s: float, a: _Armed, state: str) -> None:
        data = {"device": a.fault.device, "fault": a.fault.fault, "state": state}
        finger = getattr(a.fault, "finger", None)  # only some kinds of fault name a finger
        if finger:
            data["finger"] = finger
        if self._log is None:
            self._backlog.append((t_s, data))
        else:
            self._log("fault", t_s, **data)


def arm_faults(
    faults: Sequence[Fault],
    trial: int | None,
    devices: Mapping[str, Any],
    specs: Mapping[str, Mapping[str, Any]],
    resolvers: Sequence[FaultResolver] = (),
) -> FaultInjector | None:
    """The injector of one trial's faults on its opened devices; None when there are none.

    ``devices`` and ``specs`` are by role; ``resolvers`` find the emulator behind a real
    driver. A device that can take no injected fault (a real driver with no emulator behind
    it) is a :class:`ConfigError` naming the schedule entry.
    """
    armed = []
    for i, fault in enumerate(faults):
        if not fault.applies_to(trial):
            continue
        role = ROLE[fault.device]
        target = _target(role, devices[role], specs[role], resolvers)
        if target is None:
            raise ConfigError(
                f"faults[{i}] ({fault.device}: {fault.fault}): devices.{role} (driver "
                f"'{specs[role].get('driver')}') cannot take injected faults; only the simulated "
                "devices and the emulators of a hardware-in-the-loop bench can"
            )
        armed.append(_Armed(fault, target))
    return FaultInjector(armed) if armed else None


def _target(
    role: str, device: Any, spec: Mapping[str, Any], resolvers: Sequence[FaultResolver]
) -> FaultTarget | None:
    if isinstance(device, FaultTarget):
        return device
    for resolve in resolvers:
        target = resolve(role, spec)
        if target is not None:
            return target
    return None
