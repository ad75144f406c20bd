"""Assemble a rig for one trial from its rig file: clock, drivers, and the twin when simulated."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from softgrip_lab.core.clock import RealTimeClock, SimClock
from softgrip_lab.core.errors import ConfigError, DeviceError, VentFailed
from softgrip_lab.core.interfaces import (
    Arm,
    BendingSensor,
    Clock,
    LoadCell,
    Valves,
    Wrench,
)
from softgrip_lab.core.interrupts import deferred_signals
from softgrip_lab.core.names import FINGERS, did_you_mean
from softgrip_lab.devices.driver_registry import ROLES, driver_names, drivers
from softgrip_lab.protocol.models import ObjectSpec
from softgrip_lab.rig.fault_injection import EventLog, FaultInjector, FaultResolver, arm_faults
from softgrip_lab.rig.rigfile import DriverSpec, RigFile
from softgrip_lab.sim.arm import Vec3, axis_vector
from softgrip_lab.sim.substeps import checked_rate
from softgrip_lab.sim.world import DEFAULT_FORCE_RATE_HZ, Scene, SimWorld, build_sim_world


def scene_of(obj: ObjectSpec | None) -> Scene:
    """The simulated scene for a protocol's object (none: no object at all)."""
    if obj is None:
        return Scene(
            radius_mm=20.0,
            height_mm=84.0,
            x_mm=0.0,
            y_mm=0.0,
            fixed=True,
            mount="plate",
            present=False,
        )
    return Scene(
        radius_mm=obj.radius_mm,
        height_mm=obj.height_mm,
        x_mm=obj.x_mm,
        y_mm=obj.y_mm,
        fixed=obj.fixed,
        mount=obj.mount,
        present=True,
    )


ACTIVE_RIGS: list[Rig] = []
"""Rigs whose devices are open: what an emergency vent (a second Ctrl-C) vents."""

WorldHook = Callable[[SimWorld], None]


@dataclass(frozen=True)
class RigHooks:
    """What a caller in this process hands the rig's assembly (a hardware-in-the-loop bench,
    a test): ``world`` hooks are called with each trial's simulated world when it is created
    (the emulators attach to it); ``fault_resolvers`` find the fault target of the emulator a
    rig-file device entry points at (see :class:`softgrip_lab.testing.hil.HilBench`)."""

    world: tuple[WorldHook, ...] = ()
    fault_resolvers: tuple[FaultResolver, ...] = ()

    def __bool__(self) -> bool:
        """True when there is any hook."""
        return bool(self.world or self.fault_resolvers)

    def __add__(self, other: RigHooks) -> RigHooks:
        """Both sets of hooks, these first."""
        return RigHooks(
            (*self.world, *other.world), (*self.fault_resolvers, *other.fault_resolvers)
        )


NO_HOOKS = RigHooks()
"""No hooks: what a run outside the tests uses."""


@dataclass
class RigEnv:
    """What a driver factory may use: the rig file, the clock, the trial seed and the scene."""

    rig: RigFile
    clock: Clock
    seed: int
    scene: Scene
    record_dir: Path | None = None
    """Where a rendering device records its frames (``sglab run --record-video``)."""
    hooks: RigHooks = NO_HOOKS
    """Called with the world when it is created (:attr:`RigHooks.world`)."""
    _world: SimWorld | None = None

    def world(self) -> SimWorld:
        """The trial's simulated world, created on first use (only simulated drivers ask)."""
        if self._world is None:
            assert isinstance(self.clock, (SimClock, RealTimeClock))
            self._world = build_sim_world(
                self.rig.sim,
                self.scene,
                self.rig.Ts_s,
                self.seed,
                self.clock,
                force_rate_hz(self.rig),
            )
            for hook in self.hooks.world:
                hook(self._world)
        return self._world

    @property
    def has_world(self) -> bool:
        """True once a simulated device has created the world."""
        return self._world is not None


def force_rate_hz(rig: RigFile) -> float:
    """The twin's load-cell rate: ``devices.loadcell.rate_hz`` of a ``sim`` load cell, else
    the default (the world then feeds emulators, which keep their own rate)."""
    spec = rig.devices.loadcell
    if spec.driver != "sim":
        return DEFAULT_FORCE_RATE_HZ
    return checked_rate(getattr(spec, "rate_hz", DEFAULT_FORCE_RATE_HZ))


@dataclass
class Reading:
    """One tick's sensor reading: bending per finger, wrench, arm and object positions, and
    the load-cell samples received since the previous tick (``(n, 4)``: t_s, Fx, Fy, Fz)."""

    bending: dict[str, float]
    wrench: Wrench
    arm_mm: tuple[float, float, float]
    obj_mm: tuple[float, float]
    forces: Any = None


def seen(label: str, clock: Clock, exc: DeviceError) -> DeviceError:
    """A device's error located: which rig-file device, and the trial time it was seen."""
    return DeviceError(f"{label} at t = {clock.now():.2f} s: {exc}")


class SupervisedArm:
    """The rig's arm as steps see it: a move that ends short of its distance without a stop
    command is a :class:`DeviceError` (an arm that stops unexpectedly), whatever the driver."""

    def __init__(self, arm: Arm, clock: Clock, label: str) -> None:
        self.driver, self._clock, self._label = arm, clock, label
        self._move: tuple[tuple[float, ...], Vec3, float] | None = None

    def start_move(self, axis: str, speed_mm_s: float, distance_mm: float) -> None:
        """Start the driver's move, remembering where it started and how far it must go."""
        start = self.driver.position_mm()
        try:
            self.driver.start_move(axis, speed_mm_s, distance_mm)
        except DeviceError as exc:
            raise seen(self._label, self._clock, exc) from exc
        self._move = (start, axis_vector(axis), distance_mm)

    def is_moving(self) -> bool:
        """The driver's answer; a move over short of its distance raises."""
        try:
            moving = self.driver.is_moving()
        except DeviceError as exc:
            raise seen(self._label, self._clock, exc) from exc
        if not moving and self._move is not None:
            self._check_distance(*self._move)
        return moving

    def _check_distance(self, start: tuple[float, ...], axis: Vec3, distance_mm: float) -> None:
        self._move = None
        pos = self.driver.position_mm()
        done = sum((p - s) * a for p, s, a in zip(pos, start, axis))
        if done < distance_mm - max(0.5, 0.01 * distance_mm):  # real arms stop within ~0.1 mm
            raise seen(
                self._label,
                self._clock,
                DeviceError(
                    f"unexpected stop: the move ended after {done:.1f} of {distance_mm:g} mm "
                    "without a stop command"
                ),
            )

    def stop(self) -> None:
        """Stop the driver (an asked-for stop is not an unexpected one)."""
        self._move = None
        self.driver.stop()

    def position_mm(self) -> tuple[float, float, float]:
        """The driver's position (mm)."""
        return self.driver.position_mm()

    def close(self) -> None:
        """Stop and release the driver's arm."""
        self._move = None
        self.driver.close()


@dataclass
class Rig:
    """A rig assembled for one trial."""

    config: RigFile
    clock: Clock
    bending: BendingSensor
    valves: Valves
    loadcell: LoadCell
    arm: Arm
    world: SimWorld | None = None
    faults: FaultInjector | None = None
    labels: Mapping[str, str] = field(default_factory=dict)
    _closed: bool = field(default=False, repr=False)

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run (its vent may still have failed)."""
        return self._closed

    def _seen(self, role: str, exc: DeviceError) -> DeviceError:
        return seen(self.labels.get(role, f"devices.{role}"), self.clock, exc)

    def read(self) -> Reading:
        """Read every sensor once (missing bending as NaN); errors name the device and time."""
        try:
            raw = self.bending.read_bending()
        except DeviceError as exc:
            raise self._seen("bending", exc) from exc
        bending = {f: (math.nan if (v := raw.get(f)) is None else float(v)) for f in FINGERS}
        obj = self.world.object_position() if self.world is not None else (math.nan, math.nan)
        try:
            wrench = self.loadcell.read_wrench()
        except DeviceError as exc:
            raise self._seen("loadcell", exc) from exc
        drain = getattr(self.loadcell, "drain_samples", None)  # every sample, for forces.csv
        return Reading(
            bending, wrench, self.arm.position_mm(), obj, drain() if drain is not None else None
        )

    def write(self, duty_pct: Mapping[str, float]) -> None:
        """Command the valves' duties (%); errors name the device and time."""
        try:
            self.valves.set_duty(duty_pct)
        except DeviceError as exc:
            raise self._seen("valves", exc) from exc

    def attach_log(self, log: EventLog) -> None:
        """Write the injected faults' start and end as ``fault`` events through ``log``."""
        if self.faults is not None:
            self.faults.attach_log(log)

    def safe_state(self) -> None:
        """Vent every valve, then stop the arm (also after a failed vent); a failed vent raises
        :class:`VentFailed`. A signal meanwhile is held until both are done."""
        with deferred_signals():
            try:
                self.valves.vent()
            except Exception as exc:  # whatever broke, the operator must hear it may be inflated
                with contextlib.suppress(Exception):
                    self.arm.stop()  # a pull must not go on because the vent failed
                raise VentFailed(f"venting the valves failed: {exc}") from exc
            if self in ACTIVE_RIGS:  # vented: nothing left for an emergency vent to do
                ACTIVE_RIGS.remove(self)
            try:
                self.arm.stop()
            except Exception as exc:  # after a successful vent: a device error, not a vent failure
                raise DeviceError(f"stopping the arm failed: {exc}") from exc

    def close(self) -> None:
        """Vent, then release every device (once); releasing is best effort after the vent.

        A signal meanwhile is held until the rig is closed. The rig leaves :data:`ACTIVE_RIGS`
        only once its vent succeeded; after a failed vent its valves stay open, so that the
        emergency vent of a second Ctrl-C can try again.
        """
        if self._closed:
            return
        with deferred_signals():
            self._closed = True
            try:
                self.safe_state()
            finally:
                devices = (self.bending, self.loadcell, self.arm)
                for dev in devices if self in ACTIVE_RIGS else (*devices, self.valves):
                    with contextlib.suppress(Exception):
                        dev.close()
                if self.faults is not None:  # after the drivers let go: emulators reset
                    self.faults.close()


def _make(role: str, spec: Any, env: RigEnv) -> Any:
    """Build one device through the registry, with a did-you-mean for unknown drivers."""
    factory = drivers().get((role, spec.driver))
    if factory is None:
        names = driver_names(role)
        hint = did_you_mean(spec.driver, names) or f"; available: {', '.join(names)}"
        raise ConfigError(f"devices.{role}: unknown driver '{spec.driver}'{hint}")
    try:
        return factory(spec.model_dump(), env)
    except DeviceError:
        raise
    except ConfigError:
        raise
    except OSError as exc:
        raise DeviceError(f"devices.{role} ({spec.driver}): {exc}") from exc


def _spec(config: RigFile, role: str) -> Any:
    """The device entry of a role; a simulated bending sensor becomes a rendered camera when
    the rig asks for ``bending_source: rendered``."""
    spec = getattr(config.devices, role)
    if role == "bending" and spec.driver == "sim" and config.bending_source == "rendered":
        return DriverSpec(driver="sim_camera")
    return spec


def _filmed(made: dict[str, Any], specs: Mapping[Any, Any], env: RigEnv) -> None:
    """``--record-video`` with the twin's direct bending: film it without changing it (the
    rendered camera records the frames it measures by itself)."""
    if env.record_dir is not None and specs["bending"].driver == "sim":
        from softgrip_lab.sim.recording import recorded  # OpenCV: only when recording

        made["bending"] = recorded(made["bending"], env)


def build_rig(
    config: RigFile,
    obj: ObjectSpec | None,
    seed: int,
    record_dir: Path | None = None,
    trial: int | None = None,
    hooks: RigHooks = NO_HOOKS,
) -> Rig:
    """Open every device of the rig for one trial (simulated devices share one world).

    ``trial`` (the trial's index) selects the rig's faults that name trials; without it only
    the faults injected in every trial apply. ``hooks``: see :class:`RigHooks`.
    """
    clock = SimClock() if config.simulated else RealTimeClock()
    env = RigEnv(config, clock, seed, scene_of(obj), record_dir, hooks)
    specs = {role: _spec(config, role) for role in ROLES}
    made: dict[str, Any] = {}
    try:
        for role in ROLES:
            made[role] = _make(role, specs[role], env)
        _filmed(made, specs, env)
        dumped: dict[str, Mapping[str, Any]] = {r: spec.model_dump() for r, spec in specs.items()}
        faults = arm_faults(config.faults, trial, made, dumped, hooks.fault_resolvers)
    except BaseException:  # a device that failed to open must not leave the others open
        for dev in made.values():
            with contextlib.suppress(Exception):
                dev.close()
        raise
    labels: dict[str, str] = {
        role: f"devices.{role} ({spec.driver})" for role, spec in specs.items()
    }
    arm = SupervisedArm(made["arm"], clock, labels["arm"])
    rig = Rig(
        config,
        clock,
        made["bending"],
        made["valves"],
        made["loadcell"],
        arm,
        env.world() if env.has_world else None,
        faults,
        labels,
    )
    if faults is not None:
        clock.subscribe(faults.update)  # after the world's own listener: faults act on tick k
        faults.update(0.0)
    ACTIVE_RIGS.append(rig)
    return rig


def emergency_vent() -> list[str]:
    """Vent every open rig at once (no cleanup, no files); returns what failed."""
    failures = []
    for rig in list(ACTIVE_RIGS):
        try:
            rig.valves.vent()
        except Exception as exc:  # noqa: BLE001 - report every failure, stop at none
            failures.append(f"{rig.config.name}: {exc}")
    return failures


def close_open_rigs() -> list[str]:
    """Close every rig still open (an interrupt cut its trial before the vent); what failed.

    The last line of defence of an interrupted run: a rig whose vent failed before is vented
    again, and stays listed if that fails too.
    """
    failures = []
    with deferred_signals():
        for rig in list(ACTIVE_RIGS):
            try:
                if not rig.closed:
                    rig.close()
                    continue
                rig.valves.vent()  # its vent failed before: its valves were left open for this
                ACTIVE_RIGS.remove(rig)
                with contextlib.suppress(Exception):
                    rig.valves.close()
            except Exception as exc:  # noqa: BLE001 - every rig gets its try
                failures.append(f"{rig.config.name}: {exc}")
    return failures
