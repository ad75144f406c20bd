"""Ophyd soft devices over softgrip_lab's twin, and the Bluesky plan of one closed-loop trial.

Importable only in the benchmark environment (``bench/bluesky/setup.sh``): bluesky and ophyd
are not dependencies of softgrip-lab. ``bench/bluesky_overhead.py`` drives it.

The devices hold no physics: ``Sensors.trigger`` copies the current sample of a
:class:`~softgrip_lab.sim.world.SimWorld` into soft signals (as ``ophyd.sim.SynSignal`` does),
``Valves`` forwards each duty put to the world, ``LoopState`` carries the controllers' outputs
so that they land in the same event as the readings. Duty ``set`` completes synchronously, like
``ophyd.sim.SynAxis`` with no delay: a stock ``Signal.set`` starts a thread per call, which
would only make Bluesky look slower.
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from dataclasses import dataclass
from typing import Any

import bluesky.plan_stubs as bps
from ophyd import Component as Cpt
from ophyd import Device, Signal
from ophyd.status import Status

from softgrip_lab.control.finger import FingerController, FingerOutput
from softgrip_lab.control.references import Ramp
from softgrip_lab.core.clock import SimClock
from softgrip_lab.core.names import FINGERS
from softgrip_lab.sim.world import SimWorld

Plan = Generator[Any, Any, Any]


def _done(obj: Any) -> Status:
    """A status that is already finished (soft devices complete at once)."""
    status = Status(obj)
    status.set_finished()
    return status


class Sensors(Device):
    """Camera bending, load-cell wrench, arm and object position of the twin."""

    F1_y = Cpt(Signal, value=0.0, kind="hinted")
    F2_y = Cpt(Signal, value=0.0)
    fx = Cpt(Signal, value=0.0)
    fy = Cpt(Signal, value=0.0)
    fz = Cpt(Signal, value=0.0)
    arm_y = Cpt(Signal, value=0.0)
    obj_x = Cpt(Signal, value=0.0)
    obj_y = Cpt(Signal, value=0.0)

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.world: SimWorld | None = None

    def trigger(self) -> Status:
        """Acquire the world's current sample into the soft signals."""
        w = self.world
        assert w is not None, "bind a world first"
        bending, wrench = w.measured_bending(), w.wrench()
        obj = w.object_position()
        self.F1_y.put(bending["F1"])
        self.F2_y.put(bending["F2"])
        self.fx.put(wrench.fx)
        self.fy.put(wrench.fy)
        self.fz.put(wrench.fz)
        self.arm_y.put(w.arm_position()[1])
        self.obj_x.put(obj[0])
        self.obj_y.put(obj[1])
        return _done(self)


class Duty(Signal):
    """One valve's duty (%): a put is forwarded to the world, clamped as the board does."""

    def put(self, value: float, **kwargs: Any) -> None:
        """Hold the value and command the world's valve."""
        super().put(value, **kwargs)
        world = self.parent.world
        world.set_duty({self.attr_name: min(100.0, max(0.0, float(value)))})

    def set(self, value: float, **kwargs: Any) -> Status:
        """Put at once and return a finished status (SynAxis-style, no thread)."""
        self.put(value)
        return _done(self)


class Valves(Device):
    """The valve board: one duty signal per finger."""

    F1 = Cpt(Duty, value=0.0)
    F2 = Cpt(Duty, value=0.0)

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.world: SimWorld | None = None


class LoopState(Device):
    """The controllers' outputs per finger (reference, error, mode, contact), recorded per tick."""

    F1_ref = Cpt(Signal, value=0.0)
    F1_error = Cpt(Signal, value=0.0)
    F1_mode = Cpt(Signal, value="idle")
    F1_contact = Cpt(Signal, value=0)
    F2_ref = Cpt(Signal, value=0.0)
    F2_error = Cpt(Signal, value=0.0)
    F2_mode = Cpt(Signal, value="idle")
    F2_contact = Cpt(Signal, value=0)

    def record(self, outs: Sequence[FingerOutput]) -> None:
        """Hold this tick's controller outputs."""
        for finger, o in zip(FINGERS, outs):
            getattr(self, f"{finger}_ref").put(o.ref_deg)
            getattr(self, f"{finger}_error").put(o.error_deg)
            getattr(self, f"{finger}_mode").put(o.mode)
            getattr(self, f"{finger}_contact").put(int(o.contact))


@dataclass
class OphydTwin:
    """The ophyd devices of the twin; made once, bound to each trial's world."""

    sensors: Sensors
    valves: Valves
    state: LoopState

    @classmethod
    def make(cls) -> OphydTwin:
        """Create the devices (ophyd construction is slow: once per session, as on a beamline)."""
        return cls(Sensors(name="sensors"), Valves(name="valves"), LoopState(name="loop"))

    def bind(self, world: SimWorld) -> None:
        """Point the devices at a trial's world."""
        self.sensors.world = world
        self.valves.world = world


@dataclass(frozen=True)
class RampSpec:
    """The F1 ramp the plan tracks until contact."""

    slope_deg_s: float
    to_deg: float
    timeout_s: float


def tick(dev: OphydTwin, ctrl: dict[str, FingerController], t: float) -> Plan:
    """One tick as messages: acquire, read, update both controllers, write duties, save."""
    yield from bps.trigger(dev.sensors, wait=True)
    yield from bps.create("primary")
    reading = yield from bps.read(dev.sensors)
    outs = [ctrl[f].update(reading[f"sensors_{f}_y"]["value"], t) for f in FINGERS]
    yield from bps.mv(dev.valves.F1, outs[0].duty_pct, dev.valves.F2, outs[1].duty_pct)
    dev.state.record(outs)
    yield from bps.read(dev.state)
    yield from bps.read(dev.valves)
    yield from bps.save()
    return reading


def trial_plan(
    dev: OphydTwin, ctrl: dict[str, FingerController], clock: SimClock, Ts_s: float, ramp: RampSpec
) -> Plan:
    """One run: tick 0 idle, then F1's ramp from the measured bending, tracked until contact.

    Simulated time advances in the plan (``clock.sleep_until``): no real sleeps. Returns the
    number of ticks, counted as our engine counts them (the contact tick included).
    """
    yield from bps.open_run(md={"plan_name": "ramp_until_contact"})
    first = yield from tick(dev, ctrl, 0.0)
    start = first["sensors_F1_y"]["value"]
    ctrl["F1"].start_reference(Ramp(start, ramp.slope_deg_s, 0.0, ramp.to_deg), 0.0, True)
    k = 0
    while not ctrl["F1"].in_contact:
        k += 1
        t = round(k * Ts_s, 9)
        if t > ramp.timeout_s:  # the RunEngine closes the open run as failed
            raise RuntimeError(f"no contact on F1 within {ramp.timeout_s:g} s")
        clock.sleep_until(t)
        yield from tick(dev, ctrl, t)
    yield from bps.close_run()
    return k + 1
