"""One simulated finger's physics state (plant, kinematics, contact law, wrap friction) and its
grip on an object the arm moves; :mod:`softgrip_lab.sim.world` holds two of them."""

from __future__ import annotations

import math
from dataclasses import dataclass

from softgrip_lab.core.names import FingerName
from softgrip_lab.sim.contact import ContactLaw, FingerContact, StickSlip, finger_contact
from softgrip_lab.sim.geometry import FingerGeometry, Touch
from softgrip_lab.sim.params import SimParams
from softgrip_lab.sim.plant import ArxPlant
from softgrip_lab.sim.substeps import Between


class SimFinger:
    """One finger's physics: plant, kinematics, contact law and wrap friction."""

    def __init__(self, name: FingerName, params: SimParams, stiffness_factor: float) -> None:
        p = params.fingers[name]
        self.params = p
        self.geometry = FingerGeometry.from_params(name, p)
        self.plant = ArxPlant(p)
        self.law = ContactLaw(
            p.bending_stiffness_Nmm_per_deg * stiffness_factor,
            p.onset_gain,
            p.wrap_onset_deg,
            p.wrap_gain,
            p.onset_force_fraction,
        )
        self.friction = StickSlip(
            params.tangential_stiffness_N_per_mm,
            params.finger_object_mu_static,
            params.finger_object_mu_kinetic,
        )
        self.contact = FingerContact(math.inf, 0.0, 0.0, (0.0, 0.0))
        self.touch: Touch | None = None
        """Where the finger would touch the object at its current position (geometry)."""
        self.grip: Grip | None = None
        """The hold on an object the arm moves, from its first motion in the finger on."""
        self.released = False
        """The object slid out past the tip; no contact until it leaves the finger's reach."""

    def force(self) -> tuple[float, float]:
        """Force of this finger on the object (N): normal push plus wrap friction."""
        n = self.contact.normal
        f_n, f_t = self.contact.normal_N, self.friction.force
        a = self.grip.axis if self.grip is not None else (0.0, 0.0)
        return (f_n * n[0] + f_t * a[0], f_n * n[1] + f_t * a[1])

    def update_contact(self) -> None:
        """The contact law at the current free bending and touch (none once released)."""
        self.contact = finger_contact(self.plant.y, None if self.released else self.touch, self.law)

    def let_go(self) -> None:
        """The object has slid out of this finger's wrap."""
        self.released = True
        self.grip = None
        self.friction.reset()
        self.update_contact()


@dataclass(frozen=True, slots=True)
class Grip:
    """A finger's hold on an object the arm moves, fixed when the object starts to move in it.

    ``centre`` is where the object stood, ``axis`` the unit direction of its first motion (rig
    frame), ``wrap_rad`` the finger's wrap angle there (capstan angle of the wrap friction) and
    ``release_mm`` how far the object travels along the axis before the fingertip lets it go.
    """

    centre: tuple[float, float]
    axis: tuple[float, float]
    wrap_rad: float
    release_mm: float

    def travel_mm(self, pos: tuple[float, float]) -> float:
        """How far the object at ``pos`` has moved along the axis since the grip began (mm)."""
        return (pos[0] - self.centre[0]) * self.axis[0] + (pos[1] - self.centre[1]) * self.axis[1]


def grip_for(t: Touch | Between, centre: tuple[float, float], axis: tuple[float, float]) -> Grip:
    """The grip of a finger touching as ``t`` an object at ``centre`` that starts moving on axis.

    The fingertip holds the object at the contact point ``p``; while ``p`` lies ahead of the
    object's centre along the axis the tip hooks the object and holds it back, so the object
    is let go once its centre has travelled ``(p - centre) . axis`` (= r cos alpha, alpha the
    angle between the push and the motion): the tip is then level with the object's widest part
    and slides off it. A contact that does not lie ahead (the object moves away from the tip or
    along its side) does not hook: the geometry alone decides that contact.
    """
    ahead = (t.point_mm[0] - centre[0]) * axis[0] + (t.point_mm[1] - centre[1]) * axis[1]
    return Grip(centre, axis, t.wrap_rad, ahead if ahead > 0.0 else math.inf)
