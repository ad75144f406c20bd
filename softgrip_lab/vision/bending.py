"""The paper's bending measurement y from a finger's three marker centres (Sec. III, eq. 1).

``y = max_{k != j} arccos(r_k . r_j / (|r_k| |r_j|))`` with ``r_k`` from the centre of the circle
through the three markers to marker k. The detected markers come unordered, so the maximum over
pairs picks the two outer ones. Three collinear markers (a straight finger) give y = 0.

A finger is measured only when exactly its pattern's markers are seen (e.g. two red and one
yellow); otherwise it has no value and a reason: a guess would feed the controller a bending
that was never measured.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from softgrip_lab.vision.config import FingerMarkers, VisionSettings
from softgrip_lab.vision.markers import Blob, ColorBlobs, detect_all

Point = tuple[float, float]
_COLLINEAR_REL = 1e-12  # |cross| below this fraction of the squared extent: collinear


def circle_through(
    p1: Sequence[float], p2: Sequence[float], p3: Sequence[float]
) -> tuple[Point, float] | None:
    """Centre and radius of the circle through three points; None when they are collinear."""
    ax, ay = float(p1[0]), float(p1[1])
    # relative to p1, so far-from-origin pixel coordinates do not cost precision
    bx, by = float(p2[0]) - ax, float(p2[1]) - ay
    cx, cy = float(p3[0]) - ax, float(p3[1]) - ay
    d = 2.0 * (bx * cy - by * cx)
    extent = max(bx * bx + by * by, cx * cx + cy * cy)
    if extent == 0.0 or abs(d) <= 2.0 * _COLLINEAR_REL * extent:
        return None
    b2, c2 = bx * bx + by * by, cx * cx + cy * cy
    ux = (cy * b2 - by * c2) / d
    uy = (bx * c2 - cx * b2) / d
    return (ax + ux, ay + uy), math.hypot(ux, uy)


def bending_deg(points: Sequence[Sequence[float]]) -> float:
    """The paper's y (deg) for three marker centres, in any order; 0.0 when collinear."""
    if len(points) != 3:
        raise ValueError(f"bending needs exactly 3 points, got {len(points)}")
    circle = circle_through(*points)
    if circle is None:
        return 0.0
    (u0, v0), _ = circle
    r = [(float(p[0]) - u0, float(p[1]) - v0) for p in points]
    best = 0.0
    for a, b in combinations(r, 2):
        cos = (a[0] * b[0] + a[1] * b[1]) / (math.hypot(*a) * math.hypot(*b))
        best = max(best, math.acos(min(1.0, max(-1.0, cos))))
    return math.degrees(best)


@dataclass(frozen=True, slots=True)
class FingerMeasurement:
    """One finger's bending (deg) or why there is none, with pixel geometry for overlays."""

    finger: str
    y_deg: float | None
    reason: str | None = None
    points_px: tuple[Point, ...] = ()
    center_px: Point | None = None
    radius_px: float | None = None  # None when collinear (infinite radius) or unmeasured


@dataclass(frozen=True, slots=True)
class FrameMeasurement:
    """Every finger's measurement in one frame, and the blobs seen per color."""

    fingers: Mapping[str, FingerMeasurement]
    blobs: Mapping[str, ColorBlobs] = field(default_factory=dict)

    def bending(self) -> dict[str, float | None]:
        """y per finger (deg), None where the finger has no measurement."""
        return {name: m.y_deg for name, m in self.fingers.items()}

    def reasons(self) -> dict[str, str]:
        """Why each unmeasured finger has no value."""
        return {name: m.reason for name, m in self.fingers.items() if m.reason is not None}


def _in_roi(blob: Blob, roi: tuple[int, int, int, int] | None) -> bool:
    """True when the blob's centroid lies in the search window (or there is none)."""
    if roi is None:
        return True
    u0, v0, u1, v1 = roi
    return u0 <= blob.u < u1 and v0 <= blob.v < v1


def _count_problem(
    name: str, color: str, need: int, seen: ColorBlobs, roi: tuple[int, int, int, int] | None
) -> str | None:
    """Why ``seen`` does not hold exactly ``need`` markers of ``color``; None when it does."""
    found = [b for b in seen.blobs if _in_roi(b, roi)]
    if len(found) == need:
        return None
    msg = f"{name}: {len(found)} marker(s) of '{color}' found, expected {need}"
    rejected = [r for r in seen.rejected if _in_roi(r.blob, roi)]
    if rejected:
        msg += "; rejected: " + "; ".join(
            f"blob at ({r.blob.u:.0f}, {r.blob.v:.0f}) {r.why}" for r in rejected[:3]
        )
    return msg


def _order_problem(
    blobs_by_color: Mapping[str, ColorBlobs], cfg: FingerMarkers, name: str, points: list[Point]
) -> list[str]:
    """Why the middle marker is not between the outer two; none when it is (or has no own color)."""
    base, middle, tip = cfg.colors
    if middle in (base, tip):
        return []
    mid = next(b.centroid for b in blobs_by_color[middle].blobs if _in_roi(b, cfg.roi_px))
    # on an arc below 180 deg the outer pair spans the longest chord; a middle marker in it
    # means one blob is not the finger's sticker
    longest = max(combinations(points, 2), key=lambda ab: math.dist(ab[0], ab[1]))
    if mid not in longest:
        return []
    why = f"the '{middle}' marker is not between the '{base}' and '{tip}' ones (a stray blob?)"
    return [f"{name}: {why}"]


def measure_finger(
    blobs_by_color: Mapping[str, ColorBlobs], finger_cfg: FingerMarkers, name: str = "finger"
) -> FingerMeasurement:
    """The finger's y from its pattern's markers; None and a reason unless exactly those seen."""
    problems, points = [], []
    for color, need in finger_cfg.counts().items():
        seen = blobs_by_color.get(color, ColorBlobs(()))
        problem = _count_problem(name, color, need, seen, finger_cfg.roi_px)
        if problem is not None:
            problems.append(problem)
        else:
            points += [b.centroid for b in seen.blobs if _in_roi(b, finger_cfg.roi_px)]
    if not problems:
        problems = _order_problem(blobs_by_color, finger_cfg, name, points)
    if problems:
        return FingerMeasurement(name, None, "; ".join(problems), tuple(points))
    circle = circle_through(*points)
    center, radius = (None, None) if circle is None else circle
    return FingerMeasurement(name, bending_deg(points), None, tuple(points), center, radius)


def measure_frame(frame_bgr: np.ndarray, settings: VisionSettings) -> FrameMeasurement:
    """Detect every color once and measure every finger of ``settings`` in a BGR frame."""
    blobs = detect_all(frame_bgr, settings)
    fingers: dict[str, FingerMeasurement] = {
        name: measure_finger(blobs, cfg, name) for name, cfg in settings.fingers.items()
    }
    return FrameMeasurement(fingers, blobs)
