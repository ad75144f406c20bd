"""Contact physics, pure functions and small state: pseudo-rigid-body spring, friction, sliding.

With x = y_free - y_touch the free excess (deg: the bending the finger would have minus the
bending at which it touches the object):

* Normal force (pseudo-rigid-body 1R): the finger is a torsional spring K about its base, so the
  contact pushes along the contact normal with ``N = K x_l / lever``, ``lever`` the moment arm
  of that push about the base (geometry). While the finger conforms (the first ``e_w`` degrees of
  excess) its pad flattens and only a fraction ``f0`` of the excess loads the spring:
  ``x_l = f0 min(x, e_w) + max(0, x - e_w)``.
* Bending seen beyond touch, two stages: while conforming the markers barely move (gain ``g0``),
  which is what makes the tracking error grow and the contact detectable; past it the finger
  wraps and the seen bending grows with gain ``g``:
  ``y_seen = y_touch + g0 min(x, e_w) + g max(0, x - e_w)``. A larger ``g`` leaves the duty
  headroom that the power grasp, touched at high duty, needs.
* Wrap friction (objects moved by the arm): one stick-slip element per finger along the object's
  motion: a spring ``k_t`` while it sticks, up to ``mu_s N exp(mu_s phi)``; once it slips the
  kinetic ``mu_k N exp(mu_k phi)`` against the relative motion until the motion stops or
  reverses (capstan: a finger wrapped by phi around the object holds e^(mu phi) times more).
* Plate sliding: quasi-static, speed ``(|F| - mu m g) / c`` along the net finger force F.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from softgrip_lab.sim.geometry import Touch

STANDARD_GRAVITY = 9.80665
"""Standard gravity (m/s^2) for the plate friction force."""

Vec = tuple[float, float]


@dataclass(frozen=True, slots=True)
class FingerContact:
    """One finger against the object: bending seen, normal force, and its direction."""

    y_touch_deg: float
    y_seen_deg: float
    normal_N: float
    normal: Vec

    @property
    def in_contact(self) -> bool:
        """True while the finger presses on the object."""
        return self.normal_N > 0.0


@dataclass(frozen=True, slots=True)
class ContactLaw:
    """Pseudo-rigid-body constants of one finger: stiffness and the two-stage seen-bending gains."""

    stiffness_Nmm_per_deg: float
    onset_gain: float
    wrap_onset_deg: float
    wrap_gain: float
    onset_force_fraction: float = 1.0

    def seen_rise(self, excess_deg: float) -> float:
        """Bending the camera sees beyond touch for a free excess ``excess_deg``."""
        onset = min(excess_deg, self.wrap_onset_deg)
        return self.onset_gain * onset + self.wrap_gain * (excess_deg - onset)

    def loaded_excess(self, excess_deg: float) -> float:
        """The part of the free excess that loads the spring (deg): a fraction while conforming."""
        onset = min(excess_deg, self.wrap_onset_deg)
        return self.onset_force_fraction * onset + (excess_deg - onset)

    def normal_force(self, excess_deg: float, lever_mm: float) -> float:
        """Normal force (N) for a free excess (deg) pushing through a moment arm (mm)."""
        return self.stiffness_Nmm_per_deg * self.loaded_excess(excess_deg) / lever_mm


def finger_contact(y_free: float, t: Touch | None, law: ContactLaw) -> FingerContact:
    """The contact law for one finger with free bending ``y_free`` and touch ``t`` (None: never)."""
    if t is None or y_free <= t.y_touch_deg:
        y_touch = math.inf if t is None else t.y_touch_deg
        return FingerContact(y_touch, y_free, 0.0, (0.0, 0.0))
    excess = y_free - t.y_touch_deg
    seen = t.y_touch_deg + law.seen_rise(excess)
    return FingerContact(t.y_touch_deg, seen, law.normal_force(excess, t.lever_mm), t.normal)


class StickSlip:
    """Wrap friction of one finger contact against the object's motion along one axis.

    A spring ``k_t`` (the skin's shear stiffness) while the contact sticks, up to the static
    capacity ``mu_s N exp(mu_s phi)``; once it slips, the kinetic force ``mu_k N exp(mu_k phi)``
    against the relative motion until the motion stops or reverses. ``phi`` is the wrap angle
    (rad, capstan: a belt turning by phi holds e^(mu phi) times more); 0 gives plain Coulomb.
    :attr:`slid_mm` accumulates how far the object has slid relative to the finger.
    """

    def __init__(self, k_t: float, mu_s: float, mu_k: float) -> None:
        self._k_t, self._mu_s, self._mu_k = k_t, mu_s, mu_k
        self._stretch = 0.0  # tangential spring elongation (mm)
        self._slipping = False
        self.force = 0.0
        """Friction force on the object (N) along the motion axis; set by :meth:`update`."""
        self.slid_mm = 0.0
        """Distance the object has slid relative to the finger since the contact stuck (mm)."""

    def reset(self) -> None:
        """Lose contact: the spring relaxes and the contact sticks again next time."""
        self._stretch, self._slipping, self.force, self.slid_mm = 0.0, False, 0.0, 0.0

    @property
    def slipping(self) -> bool:
        """True while the contact slides."""
        return self._slipping

    def capacity(self, normal_N: float, wrap_rad: float = 0.0, kinetic: bool = False) -> float:
        """Friction limit (N): ``mu N exp(mu phi)``, static or kinetic."""
        mu = self._mu_k if kinetic else self._mu_s
        return mu * normal_N * math.exp(mu * wrap_rad)

    def update(self, moved_mm: float, normal_N: float, wrap_rad: float = 0.0) -> float:
        """Object moved ``moved_mm`` along the axis over one sample; returns the new force."""
        if normal_N <= 0.0:
            self.reset()
            return 0.0
        if moved_mm == 0.0 or (self._slipping and moved_mm * self._stretch < 0.0):
            self._slipping = False  # the motion stopped or reversed: the contact sticks again
        before = self._stretch
        stretch = before + moved_mm
        mu = self._mu_k if self._slipping else self._mu_s  # capacity(), inlined: the hot path
        if self._k_t * abs(stretch) > mu * normal_N * math.exp(mu * wrap_rad):
            self._slipping = True
            kinetic = self._mu_k * normal_N * math.exp(self._mu_k * wrap_rad)
            stretch = math.copysign(kinetic / self._k_t if self._k_t > 0 else 0.0, stretch)
            self.force = -math.copysign(kinetic, stretch)
        else:
            self.force = -self._k_t * stretch
        self._stretch = stretch
        self.slid_mm += abs(moved_mm - (stretch - before))
        return self.force


def slide_step(pos: Vec, force: Vec, friction_N: float, damping: float, dt_s: float) -> Vec:
    """New object position after ``dt_s`` of quasi-static sliding under ``force`` on the plate."""
    magnitude = math.hypot(force[0], force[1])
    if magnitude <= friction_N:
        return pos
    step = (magnitude - friction_N) / damping * dt_s
    return (pos[0] + step * force[0] / magnitude, pos[1] + step * force[1] / magnitude)


def plate_friction_N(mu: float, mass_kg: float) -> float:
    """Coulomb friction between object and plate (N)."""
    return mu * mass_kg * STANDARD_GRAVITY
