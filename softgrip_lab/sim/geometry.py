"""Finger kinematics against the cylinder: piecewise-constant-curvature arcs, bending at touch.

Rig frame (mm, looking down on the plate):

* The origin lies on the gripper's symmetry axis; +Y points from the finger bases toward the
  fingertips, +X toward F1. F1's base is at (+75, base_y), F2's at (-75, base_y): bases 150 mm
  apart (paper). ``base_y`` defaults to 65 mm so that both the paper's pinch position (0, 150) and
  its power-grasp position (0, 62.5) are physical: the straight tips reach y = 172, the pinch is
  touched by the fingertips from the sides (normals 14 deg from X, toward the bases), the power
  grasp by the curled fingertips hooking over the object's +Y side, and F2 reaches the
  asymmetric position (12.5, 150) with margin (up to x = 17.5). With the defaults (r = 20 mm)
  the bending at touch is 27.0 deg at the pinch, 71.9 deg at the power grasp, and 20.3 (F1) /
  35.7 (F2) deg at (12.5, 150).
* The load cell and the arm work in the paper's measurement frame, this frame turned by
  ``sensor_yaw_deg`` (180) about Z: the arm's pull "along -Y" moves the object toward +Y here,
  out of the power grasp past the fingertips (see :mod:`softgrip_lab.sim.world`).
* A straight finger points +Y. Inflated, it bends toward the axis (F1 toward -X, F2 toward +X)
  as a circular arc of length L, tangent +Y at the base, curvature theta / L, theta the tip angle.
* Three markers sit on the arc ``spacing`` apart; on a circular arc the angle they subtend at its
  centre, the paper's bending y, is ``theta * 2 spacing / L`` whatever their position s0. So the
  plant's output y (deg) converts to theta with :func:`theta_from_marker` (s0 is kept as a
  parameter for a later multi-segment model; a single arc does not depend on it).
* The cylinder (radius r, centre (x, y)) touches a finger when any point of the finger's centre
  line comes within r + w (w its half thickness); the smallest such bending is the touch. The
  contact normal is the unit vector from that point toward the cylinder centre: the direction of
  the finger's push on the object. Its moment arm about the base (``lever_mm``) turns the
  pseudo-rigid-body moment into a force; the finger's turning from base to contact (theta s / L,
  ``wrap_rad``) is the capstan angle of its wrap friction.
* Fingers do not see each other (at the power grasp their tips meet on the axis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from softgrip_lab.core.names import FingerName
from softgrip_lab.sim.params import SimFingerParams

MAX_MARKER_DEG = 180.0
"""The scan for touch covers marker angles 0..180 deg."""
SCAN_POINTS = 2049
"""Grid points of the coarse touch scan; bisection refines the first crossing."""
MIN_LEVER_MM = 1.0
"""Smallest moment arm used for the contact force (mm): a push through the base is not a lever."""
_STRAIGHT_RAD = 1e-7  # below this tip angle the arc is treated as a straight segment
_CACHE_DECIMALS = 6  # cache key resolution: 1e-6 mm


@dataclass(frozen=True, slots=True)
class FingerGeometry:
    """The kinematic view of one finger; ``inward`` is +1 if it bends toward +X, -1 toward -X."""

    base_x_mm: float
    base_y_mm: float
    length_mm: float
    marker_span_mm: float
    half_thickness_mm: float
    inward: int

    @classmethod
    def from_params(cls, name: FingerName, p: SimFingerParams) -> FingerGeometry:
        """Build from the finger's parameters; F1 bends toward -X, F2 toward +X."""
        return cls(
            p.base_x_mm,
            p.base_y_mm,
            p.length_mm,
            2.0 * p.marker_spacing_mm,
            p.half_thickness_mm,
            -1 if name == "F1" else 1,
        )

    def max_theta(self) -> float:
        """Largest tip angle of the scan (rad): 180 deg marker angle, at most a full turn."""
        return min(theta_from_marker(self, MAX_MARKER_DEG), 2.0 * math.pi)


@dataclass(frozen=True, slots=True)
class Touch:
    """Where a finger first touches the cylinder: bending, tip angle, contact point and normal.

    ``s_mm`` is the arc length of the finger's touching point (0 at the base, L at the tip),
    ``tip_mm`` the fingertip's centre-line point, ``wrap_rad`` the angle the finger turns
    between its base and the touching point (theta s / L): the capstan angle of the wrap, and
    ``lever_mm`` the moment arm of the push (along ``normal`` through ``point_mm``) about the
    finger's base, at least :data:`MIN_LEVER_MM`.
    """

    y_touch_deg: float
    theta_rad: float
    point_mm: tuple[float, float]
    normal: tuple[float, float]
    s_mm: float = 0.0
    tip_mm: tuple[float, float] = (0.0, 0.0)
    wrap_rad: float = 0.0
    lever_mm: float = 1.0


def theta_from_marker(finger: FingerGeometry, y_deg: float) -> float:
    """Tip angle (rad) of a finger whose markers subtend ``y_deg``."""
    return math.radians(y_deg) * finger.length_mm / finger.marker_span_mm


def marker_from_theta(finger: FingerGeometry, theta_rad: float) -> float:
    """Marker angle (deg) of a finger bent to tip angle ``theta_rad``."""
    return math.degrees(theta_rad) * finger.marker_span_mm / finger.length_mm


def arc_points(finger: FingerGeometry, theta_rad: float, s_mm: np.ndarray) -> np.ndarray:
    """Rig-frame points (n, 2) at arc lengths ``s_mm`` of a finger bent to ``theta_rad``."""
    a = theta_rad * np.asarray(s_mm, dtype=float) / finger.length_mm
    s = np.asarray(s_mm, dtype=float)
    # (1 - cos a) / kappa and sin a / kappa in forms that stay exact as theta -> 0
    lateral = s * (a / 2.0) * np.sinc(a / (2.0 * math.pi)) ** 2
    axial = s * np.sinc(a / math.pi)
    return np.stack([finger.base_x_mm + finger.inward * lateral, finger.base_y_mm + axial], axis=-1)


def _to_local(finger: FingerGeometry, x: float, y: float) -> tuple[float, float]:
    """Rig point -> finger frame: origin at the base, +u toward the bending side, +v along it."""
    return finger.inward * (x - finger.base_x_mm), y - finger.base_y_mm


def _arc_distance(theta: np.ndarray, u: float, v: float, length: float) -> tuple[np.ndarray, ...]:
    """Distance from (u, v) to arcs of tip angles ``theta``, and the nearest point's arc angle."""
    th = np.maximum(theta, _STRAIGHT_RAD)
    radius = length / th
    q_norm = np.hypot(u - radius, v)
    # |q| - R without cancellation when R is huge (nearly straight finger)
    radial = (u * u + v * v - 2.0 * u * radius) / (q_norm + radius)
    alpha = np.mod(np.arctan2(v, radius - u), 2.0 * math.pi)
    tip_u = radius * (1.0 - np.cos(th))
    tip_v = radius * np.sin(th)
    d_base = np.hypot(u, v)
    d_tip = np.hypot(u - tip_u, v - tip_v)
    inside = alpha <= th
    dist = np.where(inside, np.abs(radial), np.minimum(d_base, d_tip))
    phi = np.where(inside, alpha, np.where(d_base <= d_tip, 0.0, th))
    straight = theta < _STRAIGHT_RAD
    v_clamped = np.clip(v, 0.0, length)
    dist = np.where(straight, np.hypot(u, v - v_clamped), dist)
    phi = np.where(straight, 0.0, phi)
    return dist, phi


def _first_crossing(u: float, v: float, finger: FingerGeometry, reach: float) -> float | None:
    """Smallest tip angle at which the arc comes within ``reach`` of (u, v), or None."""
    grid = np.linspace(0.0, finger.max_theta(), SCAN_POINTS)
    dist, _ = _arc_distance(grid, u, v, finger.length_mm)
    hits = np.flatnonzero(dist <= reach)
    if hits.size == 0:
        return None
    i = int(hits[0])
    if i == 0:
        return 0.0
    lo, hi = float(grid[i - 1]), float(grid[i])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        d_mid, _ = _arc_distance(np.array([mid]), u, v, finger.length_mm)
        lo, hi = (mid, hi) if d_mid[0] > reach else (lo, mid)
        if hi - lo < 1e-13:
            break
    return hi


@lru_cache(maxsize=8192)
def _touch_cached(finger: FingerGeometry, x: float, y: float, r: float) -> Touch | None:
    """The uncached computation behind :func:`touch` (keys already rounded)."""
    u, v = _to_local(finger, x, y)
    theta = _first_crossing(u, v, finger, r + finger.half_thickness_mm)
    if theta is None:
        return None
    _, phi = _arc_distance(np.array([theta]), u, v, finger.length_mm)
    s = float(phi[0]) / theta * finger.length_mm if theta > _STRAIGHT_RAD else v
    s = min(max(s, 0.0), finger.length_mm)
    near, tip = arc_points(finger, theta, np.array([s, finger.length_mm]))
    d = np.array([x, y]) - near
    n = d / float(np.hypot(d[0], d[1]))
    point = (x - r * float(n[0]), y - r * float(n[1]))
    # moment arm of the contact force (along n, through the contact point) about the base
    rx, ry = point[0] - finger.base_x_mm, point[1] - finger.base_y_mm
    lever = abs(rx * float(n[1]) - ry * float(n[0]))
    return Touch(
        marker_from_theta(finger, theta),
        theta,
        point,
        (float(n[0]), float(n[1])),
        s,
        (float(tip[0]), float(tip[1])),
        theta * s / finger.length_mm,
        max(lever, MIN_LEVER_MM),
    )


def touch(finger: FingerGeometry, x_mm: float, y_mm: float, radius_mm: float) -> Touch | None:
    """Where the finger first touches a cylinder at (x, y); None if never within 0..180 deg.

    ``point_mm`` is the contact point on the cylinder surface; cached per position at 1e-6 mm.
    """
    key = (
        round(x_mm, _CACHE_DECIMALS),
        round(y_mm, _CACHE_DECIMALS),
        round(radius_mm, _CACHE_DECIMALS),
    )
    return _touch_cached(finger, *key)


def touch_bending(finger: FingerGeometry, x_mm: float, y_mm: float, radius_mm: float) -> float:
    """Smallest marker angle (deg) at which the finger touches the cylinder; inf if never."""
    t = touch(finger, x_mm, y_mm, radius_mm)
    return math.inf if t is None else t.y_touch_deg
