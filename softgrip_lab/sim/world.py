"""The simulated rig's world: two finger plants, the object, the arm, sampled once per Ts.

Each sample k -> k+1 (duties held from the valve view): the plants step, the arm moves, the object
follows the arm or slides on the plate under the previous sample's finger forces, the contacts
are recomputed at the new position, the wrap friction of an arm-moved object is updated (and a
finger lets go once the object has slid out past its tip), then the noise of the new sample is
drawn. While the arm moves an object a finger touches, the contact, slip and pull-out mechanics
run in sub-steps of at most 1 ms instead (:mod:`softgrip_lab.sim.substeps`). The load cell
samples at ``force_rate_hz`` (the rig file's ``devices.loadcell.rate_hz``, default 1000 Hz):
n = rate * Ts samples per control sample, the last of them at the control sample itself (the
value the controller reads); :meth:`SimWorld.force_samples` gives each sample's block.

All randomness comes from two generators seeded with the trial seed, each in a fixed order
whatever happens in the trial. The world's: at creation the per-trial stiffness factors (F1,
F2), then per control sample the bending noise (F1, F2) and the force noise (X, Y, Z) of the
load-cell sample at the control sample itself (the one the engine reads): 2 + 5 (k + 1) draws
after sample k, as before the load cell had its own rate (drawn ahead for
:data:`OWN_NOISE_BLOCK` samples at a time: the same numbers). The load cell's (seeded with the
trial seed and :data:`FORCE_NOISE_TAG`): X, Y, Z of every other load-cell sample in time order
(the n - 1 before each control sample k >= 1), drawn ahead in blocks of
:data:`FORCE_NOISE_BLOCK` numbers (a generator's normals do not depend on how they are split
into calls).

Physics runs in the rig frame (see :mod:`softgrip_lab.sim.geometry`). The load cell and the arm
report and move in the measurement frame, the rig frame turned by ``sensor_yaw_deg`` about Z
(180 deg: the paper's frame): a rig vector v reads R(-yaw) v, an arm displacement a moves the
object by R(yaw) a. The load cell measures the fingers' net force on the object when the object
sits on it (``mount: loadcell``) or on the arm (``mount: arm``); an object on the plate is not on
the load cell, which then reads noise only. Torques are not modelled (zero). The object's height
only matters to a later 3-D model. docs/simulated-rig.md has every equation and parameter.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal, cast

import numpy as np

from softgrip_lab.core.clock import RealTimeClock, SimClock
from softgrip_lab.core.errors import ConfigError
from softgrip_lab.core.interfaces import Wrench
from softgrip_lab.core.names import FINGERS, FingerName
from softgrip_lab.sim.arm import ArmMotion, Vec3, yaw_rotation
from softgrip_lab.sim.contact import plate_friction_N, slide_step
from softgrip_lab.sim.force_stream import SampleFrame, TwinSamples
from softgrip_lab.sim.geometry import Touch, touch
from softgrip_lab.sim.params import SimParams
from softgrip_lab.sim.soft_finger import SimFinger, grip_for
from softgrip_lab.sim.substeps import (
    Between,
    lerp_between,
    normal_forces,
    regime,
    samples_per_tick,
    substeps_per_sample,
)

DEFAULT_FORCE_RATE_HZ = 1000.0
"""The twin's load-cell rate when the rig file gives no ``devices.loadcell.rate_hz``."""
FORCE_NOISE_TAG = 0xF0CE
"""Mixed with the trial seed into the seed of the load cell's noise generator."""
FORCE_NOISE_BLOCK = 1 << 15
"""Force noise numbers drawn at once (one call per ~100 control samples at 1 kHz)."""
_NO_DRAWS = np.empty(0)
OWN_NOISE_BLOCK = 512
"""Control samples whose own draws (bending F1, F2, then X, Y, Z) are drawn at once."""

Mount = Literal["plate", "loadcell", "arm"]


@dataclass(frozen=True, slots=True)
class Scene:
    """The object of a trial: a cylinder, where it stands and what holds it."""

    radius_mm: float = 20.0
    height_mm: float = 84.0
    x_mm: float = 0.0
    y_mm: float = 150.0
    fixed: bool = True
    mount: Mount = "loadcell"
    present: bool = True

    def __post_init__(self) -> None:
        if not self.radius_mm > 0.0:
            raise ConfigError(f"object radius must be > 0 mm, got {self.radius_mm!r}")
        if self.mount not in ("plate", "loadcell", "arm"):
            raise ConfigError(f"unknown object mount {self.mount!r}")

    @property
    def slides(self) -> bool:
        """True for a free object on the plate: the only kind the fingers can push around."""
        return self.present and self.mount == "plate" and not self.fixed

    @property
    def on_load_cell(self) -> bool:
        """True when the load cell carries the object (on the plate mount or on the arm)."""
        return self.present and self.mount in ("loadcell", "arm")


@dataclass(frozen=True, slots=True)
class FingerTruth:
    """Noise-free state of one finger for tests and sample columns."""

    y_free_deg: float
    y_touch_deg: float
    y_seen_deg: float
    normal_N: float
    friction_N: float
    force_N: tuple[float, float]
    in_contact: bool
    stiffness_Nmm_per_deg: float
    released: bool = False


@dataclass(frozen=True, slots=True)
class SimTruth:
    """Read-only snapshot of the world at one sample."""

    t_s: float
    sample: int
    object_mm: tuple[float, float]
    arm_mm: Vec3
    net_force_N: tuple[float, float]
    fingers: Mapping[str, FingerTruth] = field(default_factory=dict)


class SimWorld:
    """The simulated rig's physical state; device views read and command it."""

    def __init__(
        self,
        params: SimParams,
        scene: Scene,
        Ts_s: float,
        seed: int,
        force_rate_hz: float = DEFAULT_FORCE_RATE_HZ,
    ) -> None:
        if not (math.isfinite(Ts_s) and Ts_s > 0.0):
            raise ConfigError(f"sample time must be > 0 s, got {Ts_s!r}")
        self.params, self.scene, self.Ts_s = params, scene, Ts_s
        self.force_rate_hz = float(force_rate_hz)
        self._n = samples_per_tick(self.force_rate_hz, Ts_s)
        self._q = substeps_per_sample(self.force_rate_hz)
        self._w = np.arange(1, self._n + 1) / self._n  # where each load-cell sample lies
        self._rng = np.random.default_rng(seed)
        self._force_rng = np.random.default_rng(
            np.random.SeedSequence([int(seed), FORCE_NOISE_TAG])
        )
        self._force_noise, self._force_used = np.empty(0), 0
        self._own_list: list[list[float]] = []  # drawn ahead: OWN_NOISE_BLOCK samples' worth
        self._own_used = 0
        factors = self._rng.lognormal(0.0, params.stiffness_jitter_sigma, size=len(FINGERS))
        # FINGERS is typed as plain names; its two are exactly FingerName's
        self._fingers = {
            n: SimFinger(cast(FingerName, n), params, float(f)) for n, f in zip(FINGERS, factors)
        }
        self._duty: dict[str, float] = dict.fromkeys(FINGERS, 0.0)
        self._arm = ArmMotion()
        self._yaw = yaw_rotation(params.sensor_yaw_deg)
        c, s = self._yaw  # rig -> sensor: rotate by -yaw (row vectors times this)
        self._to_sensor = np.array([[c, -s], [s, c]])
        self._obj = (scene.x_mm, scene.y_mm)
        self._touched_at: tuple[float, float] | None = None
        self._k = 0
        self._update_contacts()
        self._f_rig = self._finger_force()
        self._frame = SampleFrame(
            self._n, Ts_s, params.force_noise_N, self._to_sensor, scene.on_load_cell
        )
        self._blocks: deque[tuple[int, TwinSamples]] = deque(maxlen=64)
        self._emit(self._f_rig)

    # --- commands -------------------------------------------------------------------------
    def set_duty(self, duty_pct: Mapping[str, float]) -> None:
        """Hold these duties (%) from now on; unknown finger names raise ConfigError."""
        for name, value in duty_pct.items():
            if name not in self._duty:
                raise ConfigError(f"unknown finger {name!r}; expected one of {FINGERS}")
            self._duty[name] = float(value)

    def duty(self) -> dict[str, float]:
        """The duties currently held (%)."""
        return dict(self._duty)

    @property
    def arm(self) -> ArmMotion:
        """The arm's motion state (arm frame); the object follows it when ``mount`` is arm."""
        return self._arm

    # --- time -----------------------------------------------------------------------------
    @property
    def t_s(self) -> float:
        """Time of the current sample (s)."""
        return self._k * self.Ts_s

    def advance_to(self, t_s: float) -> None:
        """Integrate every whole sample up to ``t_s`` (a clock listener)."""
        # a small tolerance so that k * Ts computed in floating point counts as sample k
        target = math.floor(t_s / self.Ts_s + 1e-6)
        while self._k < target:
            self.step()

    def step(self) -> None:
        """Integrate exactly one sample (in sub-steps while the arm moves a touched object)."""
        y0 = [f.plant.y for f in self._fingers.values()]
        for name, finger in self._fingers.items():
            finger.plant.step(self._duty[name])
        if self.scene.mount == "arm" and self.scene.present and self._arm.moving():
            end = self._object_at(self._arm.path(self.Ts_s, 1)[0])
            ends = [touch(f.geometry, *end, self.scene.radius_mm) for f in self._fingers.values()]
            if self._touched_within(ends):
                path = [self._object_at(p) for p in self._arm.path(self.Ts_s, self._n * self._q)]
                self._arm.advance(self.Ts_s)
                self._k += 1
                f0, forces = self._f_rig, self._substeps(y0, path, ends)
                self._f_rig = self._finger_force()
                self._emit(f0, forces)
                return
        self._coarse_step(y0)

    def _coarse_step(self, y0: list[float]) -> None:
        """One whole sample: object, contacts and friction once, forces from the contact law."""
        self._arm.advance(self.Ts_s)
        before = self._obj
        touched_before = [f.touch for f in self._fingers.values()]
        self._obj = self._next_object_position()
        self._k += 1
        self._update_contacts()
        if self.scene.mount == "arm":
            self._update_friction(before, touched_before)
        f0, self._f_rig = self._f_rig, self._finger_force()
        moved = self._obj != before
        self._emit(f0, None if moved or not self._regime_changed(y0) else self._law_forces(y0))

    def _touched_within(self, ends: list[Touch | None]) -> bool:
        """True when a finger touches the object now or will at the end of this sample."""
        for finger, end in zip(self._fingers.values(), ends):
            if finger.contact.in_contact or finger.grip is not None:
                return True
            if not finger.released and end is not None and finger.plant.y > end.y_touch_deg:
                return True
        return False

    def _substeps(
        self, y0: list[float], path: list[tuple[float, float]], ends: list[Touch | None]
    ) -> np.ndarray:
        """The sample in ``len(path)`` sub-steps; the net force at each load-cell sample.

        Each sub-step is :meth:`_coarse_step`'s contact law and :meth:`_update_friction`
        written out for one sub-step (no objects per finger and sub-step: this is the twin's
        innermost loop); the contacts are made exact at the end.
        """
        fingers = list(self._fingers.values())
        starts = [f.touch for f in fingers]
        y1 = [f.plant.y for f in fingers]
        start, m, q = self._obj, len(path), self._q
        span = math.hypot(path[-1][0] - start[0], path[-1][1] - start[1])
        out = np.empty((self._n, 2))
        now: list[Touch | Between | None] = list(starts)  # each finger's touch at this sub-step
        for j, pos in enumerate(path, start=1):
            before, self._obj = self._obj, pos
            dx, dy = pos[0] - before[0], pos[1] - before[1]
            lam = math.hypot(pos[0] - start[0], pos[1] - start[1]) / span if span else 1.0
            w = j / m
            fx = fy = 0.0
            for i, (finger, a, b, ya, yb) in enumerate(zip(fingers, starts, ends, y0, y1)):
                t_prev = now[i]
                t = now[i] = lerp_between(a, b, lam) if j < m else b
                if finger.released:
                    if t is not None:
                        continue  # let go: no contact while the object is in its reach
                    finger.released = False  # the object has left the finger's reach
                f = self._substep_force(finger, t, t_prev, ya + (yb - ya) * w, before, dx, dy)
                if f is not None:
                    fx, fy = fx + f[0], fy + f[1]
            if j % q == 0:
                out[j // q - 1] = (fx, fy)
        self._touched_at = self._obj
        for finger, b in zip(fingers, ends):
            finger.touch = b
            finger.update_contact()
        return out

    def _substep_force(
        self,
        finger: SimFinger,
        t: Touch | Between | None,
        t_prev: Touch | Between | None,
        y: float,
        before: tuple[float, float],
        dx: float,
        dy: float,
    ) -> tuple[float, float] | None:
        """One finger over one sub-step (object moved by dx, dy from ``before``): its contact
        at free bending ``y``, grip, stick-slip and release; its force on the object."""
        if t is None or y <= t.y_touch_deg:
            if finger.grip is not None:
                finger.friction.reset()
                finger.grip = None
            return None
        normal = finger.law.normal_force(y - t.y_touch_deg, t.lever_mm)
        n = t.normal
        if finger.grip is None:
            step = math.hypot(dx, dy)
            if step == 0.0 or t_prev is None:
                return (normal * n[0], normal * n[1])
            finger.grip = grip_for(t_prev, before, (dx / step, dy / step))
        g = finger.grip
        f_t = finger.friction.update(dx * g.axis[0] + dy * g.axis[1], normal, g.wrap_rad)
        if g.travel_mm(self._obj) >= g.release_mm:
            finger.let_go()
            return None
        return (normal * n[0] + f_t * g.axis[0], normal * n[1] + f_t * g.axis[1])

    def _regime_changed(self, y0: list[float]) -> bool:
        """True when a finger's contact law changed piece over the sample (the forces between
        the samples are then not linear in time)."""
        for finger, y in zip(self._fingers.values(), y0):
            t = finger.touch
            if t is not None and not finger.released:
                law, y_t = finger.law, t.y_touch_deg
                if regime(law, y - y_t) != regime(law, finger.plant.y - y_t):
                    return True
        return False

    def _law_forces(self, y0: list[float]) -> np.ndarray:
        """Net force (rig frame) at each load-cell sample of a sample with the object still:
        the contact law at the interpolated bending, plus the wrap friction held."""
        out = np.zeros((self._n, 2))
        for finger, y in zip(self._fingers.values(), y0):
            t = None if finger.released else finger.touch
            if t is not None:
                normal = normal_forces(finger.law, y + (finger.plant.y - y) * self._w, t)
                out += np.multiply.outer(normal, t.normal)
            if finger.grip is not None:
                out += np.multiply(finger.friction.force, finger.grip.axis)
        return out

    def _object_at(self, arm: Vec3) -> tuple[float, float]:
        """Where the object on the arm is when the arm is at ``arm`` (mm, rig frame)."""
        c, s = self._yaw
        return (
            self.scene.x_mm + c * arm[0] - s * arm[1],
            self.scene.y_mm + s * arm[0] + c * arm[1],
        )

    def _next_object_position(self) -> tuple[float, float]:
        """Where the object is at the end of this sample."""
        if self.scene.mount == "arm" and self.scene.present:
            return self._object_at(self._arm.position())
        if self.scene.slides:
            p = self.params
            friction = plate_friction_N(p.plate_friction, p.object_mass_kg)
            return slide_step(
                self._obj, self._finger_force(), friction, p.slide_damping_N_s_per_mm, self.Ts_s
            )
        return self._obj

    def _update_contacts(self) -> None:
        """Recompute every finger's touch (if the object moved) and contact law."""
        moved = self._obj != self._touched_at
        self._touched_at = self._obj
        for finger in self._fingers.values():
            if moved:
                finger.touch = (
                    touch(finger.geometry, self._obj[0], self._obj[1], self.scene.radius_mm)
                    if self.scene.present
                    else None
                )
            if finger.released and finger.touch is None:
                finger.released = False  # the object has left the finger's reach
            finger.update_contact()

    def _update_friction(
        self, before: tuple[float, float], touched_before: list[Touch | None]
    ) -> None:
        """Wrap friction against arm-imposed motion (on the plate it is in the slide damping).

        A finger in contact grips the object when it first moves in it (from where it touched it
        then); per sample the wrap sticks or slips along the grip's axis, and the finger lets go
        once the object has travelled the grip's ``release_mm`` along it.
        """
        dx, dy = self._obj[0] - before[0], self._obj[1] - before[1]
        step = math.hypot(dx, dy)
        for finger, t0 in zip(self._fingers.values(), touched_before):
            if not finger.contact.in_contact:
                if finger.grip is not None:
                    finger.friction.reset()
                    finger.grip = None
                continue
            if finger.grip is None:
                if step == 0.0 or t0 is None:
                    continue
                finger.grip = grip_for(t0, before, (dx / step, dy / step))
            g = finger.grip
            finger.friction.update(
                dx * g.axis[0] + dy * g.axis[1], finger.contact.normal_N, g.wrap_rad
            )
            if g.travel_mm(self._obj) >= g.release_mm:
                finger.let_go()

    def _emit(self, f0: tuple[float, float], forces: np.ndarray | None = None) -> None:
        """This sample's noise draws (bending F1, F2, then X, Y, Z per load-cell sample) and its
        load-cell samples: the noise-free net force (rig frame) goes linearly from ``f0`` to
        the current one over the sample, unless ``forces`` gives it at each load-cell sample."""
        n = 1 if self._k == 0 else self._n
        i = self._own_used
        if i == len(self._own_list):
            self._own_list = self._rng.standard_normal((OWN_NOISE_BLOCK, len(FINGERS) + 3)).tolist()
            i = 0
        self._own_used = i + 1
        own = self._noise = self._own_list[i]
        zf = self._force_draws(3 * (n - 1)) if n > 1 else _NO_DRAWS
        f1 = self._f_rig
        df = (f1[0] - f0[0], f1[1] - f0[1])
        nx, ny, nz = own[len(FINGERS) :]
        ends = (self.t_s - self.Ts_s, f0[0], f0[1], df[0], df[1], nx, ny, nz)
        self._blocks.append((self._k, TwinSamples(self._frame, zf, ends, forces)))
        sigma = self.params.force_noise_N
        fx, fy = f1 if self.scene.on_load_cell else (0.0, 0.0)
        c, s = self._yaw  # rig -> sensor: rotate by -yaw
        self._wrench = Wrench(
            c * fx + s * fy + sigma * nx, c * fy - s * fx + sigma * ny, sigma * nz, t_s=self.t_s
        )

    def _force_draws(self, count: int) -> np.ndarray:
        """The next ``count`` numbers of the load cell's noise stream (a view, never reused)."""
        if self._force_used + count > len(self._force_noise):
            fresh = self._force_rng.standard_normal(max(FORCE_NOISE_BLOCK, count))
            self._force_noise = np.concatenate([self._force_noise[self._force_used :], fresh])
            self._force_used = 0
        z = self._force_noise[self._force_used : self._force_used + count]
        self._force_used += count
        return z

    def _finger_force(self) -> tuple[float, float]:
        """Net force of both fingers on the object (N), noise free."""
        fx = fy = 0.0
        for finger in self._fingers.values():
            f = finger.force()
            fx, fy = fx + f[0], fy + f[1]
        return (fx, fy)

    # --- measurements ---------------------------------------------------------------------
    def measured_bending(self) -> dict[str, float | None]:
        """Camera bending per finger (deg): what the finger shows plus camera noise."""
        return {
            name: f.contact.y_seen_deg + f.params.bending_noise_deg * self._noise[i]
            for i, (name, f) in enumerate(self._fingers.items())
        }

    def wrench(self) -> Wrench:
        """Load-cell reading (sensor frame) at the current sample: the fingers' net force if it
        carries the object, with the noise of this load-cell sample."""
        return self._wrench

    def force_samples(self, after: int = -1) -> list[tuple[int, TwinSamples]]:
        """The load-cell samples of every control sample after ``after`` (the newest 64 kept):
        ``(k, samples)``; ``np.asarray(samples)`` is ``(n, 4)``: t_s, Fx, Fy, Fz (N, sensor
        frame, noise included) over ``((k - 1) Ts, k Ts]`` (just t = 0 for k = 0)."""
        newer: list[tuple[int, TwinSamples]] = []
        for k, b in reversed(self._blocks):  # the newest first: usually just one is wanted
            if k <= after:
                break
            newer.append((k, b))
        return newer[::-1]

    def newest_samples(self) -> tuple[int, TwinSamples]:
        """``(k, samples)`` of the newest control sample (see :meth:`force_samples`)."""
        return self._blocks[-1]

    def object_position(self) -> tuple[float, float]:
        """The object's centre (mm, rig frame)."""
        return self._obj

    def arm_position(self) -> Vec3:
        """The arm's displacement since the trial started (mm, arm frame)."""
        return self._arm.position()

    def truth(self) -> SimTruth:
        """Noise-free snapshot: object position, per-finger free/touch/seen bending and forces."""
        fingers = {
            name: FingerTruth(
                f.plant.y,
                f.contact.y_touch_deg,
                f.contact.y_seen_deg,
                f.contact.normal_N,
                f.friction.force,
                f.force(),
                f.contact.in_contact,
                f.law.stiffness_Nmm_per_deg,
                f.released,
            )
            for name, f in self._fingers.items()
        }
        return SimTruth(
            self.t_s, self._k, self._obj, self._arm.position(), self._finger_force(), fingers
        )


def build_sim_world(
    params: SimParams,
    scene: Scene,
    Ts_s: float,
    seed: int,
    clock: SimClock | RealTimeClock,
    force_rate_hz: float = DEFAULT_FORCE_RATE_HZ,
) -> SimWorld:
    """Create a world and subscribe it to ``clock`` so it integrates as simulated time advances."""
    world = SimWorld(params, scene, Ts_s, seed, force_rate_hz)
    clock.subscribe(world.advance_to)
    return world
