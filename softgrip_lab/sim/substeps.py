"""The twin between two control samples: sub-steps of the mechanics and the load cell's samples.

The plant is identified per control sample (Ts), so the free bending is known at the samples
only; in between it is taken linear (the valve's duty is held over the sample). Within a sample:

* While the arm moves an object that a finger touches (or starts to touch), the contact, wrap
  friction and pull-out mechanics integrate in sub-steps of at most :data:`MAX_SUBSTEP_S`: the
  object follows the arm, each finger's contact law is evaluated at the interpolated bending,
  its stick-slip element takes the sub-step's motion, and it lets go at the sub-step the object
  has travelled past its release. The touch geometry is computed exactly at the control
  samples (the expensive part) and interpolated linearly in between (it changes smoothly along
  a pull; where the object enters or leaves a finger's reach the touch switches at mid-sample).
* Otherwise nothing moves but the bending, and the forces between the samples follow from the
  contact law at the interpolated bending: linear where every finger stays in one regime of its
  law (free, conforming, wrapping), else evaluated at each load-cell sample. A free object
  sliding on the plate moves once per sample (its quasi-static slide), with its forces
  interpolated.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.sim.contact import ContactLaw
from softgrip_lab.sim.geometry import Touch

MAX_SUBSTEP_S = 0.001
"""Longest sub-step of the contact mechanics while the arm moves a touched object (s)."""


def samples_per_tick(rate_hz: float, Ts_s: float) -> int:
    """Load-cell samples per control sample; the rate must be a whole multiple of 1/Ts."""
    n = rate_hz * Ts_s
    if not (math.isfinite(n) and n >= 1.0 and abs(n - round(n)) < 1e-6 * max(1.0, n)):
        raise ConfigError(
            f"devices.loadcell.rate_hz = {rate_hz:g} Hz gives {n:g} samples per "
            f"control period Ts_s = {Ts_s:g} s; it must be a whole multiple of "
            f"1/Ts = {1.0 / Ts_s:g} Hz"
        )
    return round(n)


def checked_rate(rate: object) -> float:
    """A load-cell rate from a rig file: a number of Hz in (0, 100000]."""
    if isinstance(rate, bool) or not isinstance(rate, int | float) or not 0 < rate <= 100_000:
        raise ConfigError(
            f"devices.loadcell.rate_hz must be a number of Hz in (0, 100000], not {rate!r}"
        )
    return float(rate)


def substeps_per_sample(rate_hz: float) -> int:
    """Sub-steps per load-cell sample, so that each lasts at most :data:`MAX_SUBSTEP_S`."""
    return max(1, math.ceil(1.0 / (rate_hz * MAX_SUBSTEP_S) - 1e-9))


class Between(NamedTuple):
    """A touch interpolated between two control samples' touches: only the fields that a
    sub-step's contact, grip and release read (a full :class:`Touch` costs twice as much)."""

    y_touch_deg: float
    point_mm: tuple[float, float]
    normal: tuple[float, float]
    wrap_rad: float
    lever_mm: float


def lerp_between(a: Touch | None, b: Touch | None, lam: float) -> Touch | Between | None:
    """The touch a fraction ``lam`` of the way from ``a`` to ``b`` (the nearer one if either
    is None: the object enters or leaves the finger's reach at mid-sample)."""
    if a is None or b is None:
        return a if lam < 0.5 else b
    if lam <= 0.0:
        return a
    if lam >= 1.0:
        return b
    nx = a.normal[0] + lam * (b.normal[0] - a.normal[0])
    ny = a.normal[1] + lam * (b.normal[1] - a.normal[1])
    norm = math.hypot(nx, ny) or 1.0
    return Between(
        a.y_touch_deg + lam * (b.y_touch_deg - a.y_touch_deg),
        (
            a.point_mm[0] + lam * (b.point_mm[0] - a.point_mm[0]),
            a.point_mm[1] + lam * (b.point_mm[1] - a.point_mm[1]),
        ),
        (nx / norm, ny / norm),
        a.wrap_rad + lam * (b.wrap_rad - a.wrap_rad),
        a.lever_mm + lam * (b.lever_mm - a.lever_mm),
    )


def regime(law: ContactLaw, excess_deg: float) -> int:
    """The contact law's linear piece a free excess lies on: 0 free, 1 conforming, 2 wrapping."""
    if excess_deg <= 0.0:
        return 0
    return 1 if excess_deg <= law.wrap_onset_deg else 2


def normal_forces(law: ContactLaw, y_deg: np.ndarray, t: Touch) -> np.ndarray:
    """The contact law's normal force (N) at each free bending of ``y_deg`` against touch ``t``."""
    excess = np.maximum(y_deg - t.y_touch_deg, 0.0)
    onset = np.minimum(excess, law.wrap_onset_deg)
    loaded = law.onset_force_fraction * onset + (excess - onset)
    return law.stiffness_Nmm_per_deg * loaded / t.lever_mm
