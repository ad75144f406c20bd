"""Device views of the simulated rig: the interfaces of ``softgrip_lab.devices`` over a SimWorld.

The views hold no physics; they read or command the world. :class:`StubArm` is the exception: an
arm for rigs without one, integrating its commanded motion against a clock, with no world at all.

Every view takes injected faults (``start_fault`` / ``end_fault``, driven by
:mod:`softgrip_lab.rig.fault_schedule`) and then shows what the real device and its driver show:
the same ``DeviceError`` text, missing bending, a stale frame (texts in :mod:`.faults`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from softgrip_lab.core.errors import DeviceError
from softgrip_lab.core.interfaces import Clock, Wrench
from softgrip_lab.core.names import FINGERS
from softgrip_lab.devices.driver_registry import register_driver
from softgrip_lab.devices.loadcell.streaming import (
    GAMMA_RANGE,
    Range6,
    check_range,
    stale_message,
    status_message,
)
from softgrip_lab.sim import fault_symptoms as txt
from softgrip_lab.sim.arm import ArmMotion, Vec3
from softgrip_lab.sim.env import SimEnv
from softgrip_lab.sim.force_stream import TwinSamples
from softgrip_lab.sim.world import SimWorld

_NO_SAMPLES = np.empty((0, 4))


class SimBending:
    """Bending sensor (camera) of the simulated rig."""

    def __init__(self, world: SimWorld, max_age_s: float = txt.CAMERA_MAX_AGE_S) -> None:
        self._world = world
        self.max_age_s = max_age_s
        self._fault: str | None = None
        self._finger: str | None = None
        self._frame: tuple[float, Mapping[str, float | None]] = (0.0, {})

    def read_bending(self) -> Mapping[str, float | None]:
        """The current sample's bending per finger (deg), camera noise included."""
        if self._fault is None:
            return self._world.measured_bending()
        if self._fault == "markers_lost":
            return {
                f: None if self._finger in (None, f) else y
                for f, y in self._world.measured_bending().items()
            }
        t_frame, values = self._frame  # frames_stalled: the newest frame stops changing
        if self._world.t_s - t_frame > self.max_age_s + 1e-9:
            return dict.fromkeys(FINGERS)  # as the camera driver drops a stale frame
        return values

    def start_fault(self, fault: str, finger: str | None) -> None:
        """markers_lost (``finger``, or both when None) or frames_stalled, from now on."""
        self._fault, self._finger = fault, finger
        self._frame = (self._world.t_s, self._world.measured_bending())

    def end_fault(self, fault: str) -> None:
        """Fresh frames with every marker again."""
        self._fault = None

    def close(self) -> None:
        """Nothing to release."""


class SimValves:
    """Valve board of the simulated rig: duties are clamped to 0..100 % and held by the world."""

    def __init__(self, world: SimWorld) -> None:
        self._world = world
        self._fault: str | None = None
        self._lost = False  # a pulled cable: the driver stays disconnected for the trial
        self._tripped = False

    def set_duty(self, duty_pct: Mapping[str, float]) -> None:
        """Command duties (%), clamped to 0..100 as the PWM board would."""
        duty = {name: min(100.0, max(0.0, float(d))) for name, d in duty_pct.items()}
        if self._fault or self._lost or self._tripped:
            self._faulty("D", duty)
        else:
            self._world.set_duty(duty)

    def vent(self) -> None:
        """0 % on every channel."""
        vented = dict.fromkeys(FINGERS, 0.0)
        if self._fault or self._lost or self._tripped:
            self._faulty("V", vented)
        else:
            self._world.set_duty(vented)

    def _faulty(self, letter: str, duty: dict[str, float]) -> None:
        """A command to a faulty board: what the board does, and the error the driver raises."""
        if self._lost:
            raise DeviceError(txt.valve_board_error("disconnect", letter))
        if self._tripped:
            if letter == "D":
                raise DeviceError(txt.valve_board_error("watchdog_trip", letter))
            self._tripped = False  # V re-arms a tripped watchdog
        if self._fault in ("timeout", "corrupt_reply"):
            self._world.set_duty(duty)  # the board obeys; only its replies are lost or garbled
            raise DeviceError(txt.valve_board_error(self._fault, letter))
        self._world.set_duty(duty)

    def start_fault(self, fault: str, finger: str | None) -> None:
        """disconnect, timeout, corrupt_reply or watchdog_trip, from now on."""
        self._fault = fault
        self._lost = self._lost or fault == "disconnect"
        if fault == "watchdog_trip" and any(self._world.duty().values()):
            self._world.set_duty(dict.fromkeys(FINGERS, 0.0))  # the firmware vents
            self._tripped = True  # only an armed watchdog (a valve open) trips

    def end_fault(self, fault: str) -> None:
        """Replies come back; a pulled cable and a tripped watchdog stay as they are."""
        self._fault = None

    def close(self) -> None:
        """Vent; nothing else to release."""
        self.vent()


class SimLoadCell:
    """Six-axis load cell of the simulated rig."""

    def __init__(
        self,
        world: SimWorld,
        max_age_s: float = txt.LOADCELL_MAX_AGE_S,
        ranges: Range6 = GAMMA_RANGE,
    ) -> None:
        self._world = world
        self.max_age_s, self.ranges = max_age_s, ranges
        self._fault: str | None = None
        self._held = Wrench()
        self._error_frames = 0
        self._taken = -1  # the last world sample whose load-cell samples were drained

    def drain_samples(self) -> Any:
        """Every load-cell sample since the previous call (at the world's ``force_rate_hz``):
        ``np.asarray`` of it is ``(n, 4)``: t_s, Fx, Fy, Fz. None arrive while the sensor is
        silent (a timeout fault)."""
        newest = self._world.newest_samples()
        if newest[0] == self._taken + 1 and self._fault is None:  # the usual tick: one sample
            self._taken = newest[0]
            return newest[1]
        blocks = self._world.force_samples(self._taken)
        if not blocks:
            return _NO_SAMPLES
        self._taken = blocks[-1][0]
        if self._fault == "timeout":
            return _NO_SAMPLES
        if self._fault == "overload":
            return np.concatenate([np.asarray(b) for _, b in blocks]) + (
                0.0,
                0.0,
                0.0,
                txt.OVERLOAD_FZ_N,
            )
        if len(blocks) == 1:
            return blocks[0][1]  # computed with its neighbours when forces.csv is written
        return TwinSamples.concat([b for _, b in blocks])

    def read_wrench(self) -> Wrench:
        """The current sample's wrench (N, rig frame), noise included."""
        # the twin's forces stay far below the rated range: checked only under a fault
        return self._world.wrench() if self._fault is None else self._faulty()

    def _faulty(self) -> Wrench:
        """The reading, or the driver's error, under the injected fault."""
        if self._fault == "timeout":
            age = self._world.t_s - self._held.t_s
            if age > self.max_age_s + 1e-9:
                raise DeviceError(stale_message(age, self.max_age_s))
            return self._held
        if self._fault == "error_frame":
            self._error_frames += 1
            raise DeviceError(txt.error_frame_error(self._error_frames))
        if self._fault == "status_fault":
            raise DeviceError(status_message(txt.LOADCELL_STATUS))
        w = self._world.wrench()
        w = replace(w, fz=w.fz + txt.OVERLOAD_FZ_N)
        check_range((w.fx, w.fy, w.fz, w.tx, w.ty, w.tz), self.ranges)
        return w

    def start_fault(self, fault: str, finger: str | None) -> None:
        """timeout, error_frame, status_fault or overload, from now on."""
        self._fault, self._held = fault, self._world.wrench()

    def end_fault(self, fault: str) -> None:
        """Fresh, valid samples again."""
        self._fault = None

    def close(self) -> None:
        """Nothing to release."""


class SimArm:
    """The arm of the simulated rig: moves the world's arm, and the object if it carries it."""

    def __init__(self, world: SimWorld) -> None:
        self._world = world
        self._fault: str | None = None

    def start_move(self, axis: str, speed_mm_s: float, distance_mm: float) -> None:
        """Start a straight move; it advances one sample at a time with the world."""
        if self._fault:
            raise DeviceError(self._fault)
        self._world.arm.start(axis, speed_mm_s, distance_mm)

    def is_moving(self) -> bool:
        """True while the move has distance left."""
        if self._fault:
            raise DeviceError(self._fault)
        return self._world.arm.moving()

    def start_fault(self, fault: str, finger: str | None) -> None:
        """fault (halt and refuse moves) or unexpected_stop (halt, no error), now."""
        self._world.arm.stop()
        self._fault = txt.ARM_FAULT if fault == "fault" else None

    def end_fault(self, fault: str) -> None:
        """The arm recovered from its fault."""
        self._fault = None

    def stop(self) -> None:
        """Stop where the arm is."""
        self._world.arm.stop()

    def position_mm(self) -> Vec3:
        """Displacement since the trial started (mm, arm frame)."""
        return self._world.arm_position()

    def close(self) -> None:
        """Stop the arm."""
        self.stop()


class StubArm:
    """An arm for rigs without one: integrates the commanded motion against ``clock.now()``."""

    def __init__(self, clock: Clock) -> None:
        self._clock = clock
        self._motion = ArmMotion()
        self._t = clock.now()
        self._fault: str | None = None

    def _catch_up(self) -> None:
        """Advance the motion to the clock's present."""
        now = self._clock.now()
        if now > self._t:
            self._motion.advance(now - self._t)
        self._t = now

    def start_move(self, axis: str, speed_mm_s: float, distance_mm: float) -> None:
        """Start a straight move from the current position, now."""
        self._catch_up()
        if self._fault:
            raise DeviceError(self._fault)
        self._motion.start(axis, speed_mm_s, distance_mm)

    def is_moving(self) -> bool:
        """True until the commanded distance has been covered."""
        self._catch_up()
        if self._fault:
            raise DeviceError(self._fault)
        return self._motion.moving()

    def start_fault(self, fault: str, finger: str | None) -> None:
        """fault (halt and refuse moves) or unexpected_stop (halt, no error), now."""
        self.stop()
        self._fault = txt.ARM_FAULT if fault == "fault" else None

    def end_fault(self, fault: str) -> None:
        """The arm recovered from its fault."""
        self._fault = None

    def stop(self) -> None:
        """Stop where the arm is now."""
        self._catch_up()
        self._motion.stop()

    def position_mm(self) -> Vec3:
        """Displacement since creation (mm)."""
        self._catch_up()
        return self._motion.position()

    def close(self) -> None:
        """Stop the arm."""
        self.stop()


@register_driver("bending", "sim")
def sim_bending(spec: dict[str, Any], env: SimEnv) -> SimBending:
    """Bending from the simulated fingers (with the twin's camera noise)."""
    return SimBending(env.world())


@register_driver("valves", "sim")
def sim_valves(spec: dict[str, Any], env: SimEnv) -> SimValves:
    """Valves that drive the simulated fingers' plant."""
    return SimValves(env.world())


@register_driver("loadcell", "sim")
def sim_loadcell(spec: dict[str, Any], env: SimEnv) -> SimLoadCell:
    """The net force of the simulated fingers on the object, with sensor noise."""
    return SimLoadCell(env.world())


@register_driver("arm", "sim")
def sim_arm(spec: dict[str, Any], env: SimEnv) -> SimArm:
    """An arm that moves the simulated object."""
    return SimArm(env.world())


@register_driver("arm", "stub")
def stub_arm(spec: dict[str, Any], env: SimEnv) -> SimArm | StubArm:
    """No real arm: on a simulated rig it drags the simulated object, else it integrates time."""
    if env.has_world:
        return SimArm(env.world())
    return StubArm(env.clock)
