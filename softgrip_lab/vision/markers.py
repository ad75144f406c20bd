"""Colored sticker detection: HSV masks, morphology, external contours, centroids from moments.

Pure functions on numpy arrays. The frame is converted to HSV once; each color's mask is the
union of its HSV boxes (red takes two, its hue wraps at 0/180), cleaned by an opening (speckle)
and a closing (pinholes). Every external contour is a candidate; it is a marker when its area and
circularity ``4 pi A / P^2`` are plausible, else it is kept as rejected, with why, so that a
finger's "no value" can say what was seen. Blobs are listed top to bottom (by v, then u).

:func:`detect_all` gives the same blobs as the whole-frame :func:`detect_all_full` (up to
features thinner than two pixels, which the opening removes anyway) in a fraction of the time: a
half-resolution pass finds the windows where any color could be (the loosest saturation/value box
of all colors, any hue), and only those windows are converted, masked and measured, at full
resolution, so the centroids keep their sub-pixel accuracy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from softgrip_lab.vision.config import Hsv, MarkerColor, VisionSettings

_NOISE_FRACTION = 0.25  # contours below this fraction of min_area_px are noise, not reported
_PAD_PX = 6  # margin of a full-resolution window around its half-resolution region
Window = tuple[int, int, int, int]


@dataclass(frozen=True, slots=True)
class Blob:
    """One connected region of a color: centroid (px), area (px^2), circularity (1)."""

    u: float
    v: float
    area: float
    circularity: float

    @property
    def centroid(self) -> tuple[float, float]:
        """The centroid (u, v) in pixels."""
        return (self.u, self.v)


@dataclass(frozen=True, slots=True)
class Rejected:
    """A blob that is not a plausible marker, and why."""

    blob: Blob
    why: str


@dataclass(frozen=True, slots=True)
class ColorBlobs:
    """What one color's mask holds: plausible markers and rejected blobs."""

    blobs: tuple[Blob, ...]
    rejected: tuple[Rejected, ...] = ()


@lru_cache(maxsize=16)
def _kernel(size: int) -> np.ndarray | None:
    """An elliptic structuring element, or None when ``size`` turns the operation off."""
    return None if size <= 1 else cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))


def raw_mask(hsv: np.ndarray, color: MarkerColor) -> np.ndarray:
    """The 0/255 union of the color's HSV boxes in an HSV image, before morphology."""
    mask = None
    for r in color.ranges:
        m = cv2.inRange(hsv, r.lo, r.hi)
        mask = m if mask is None else cv2.bitwise_or(mask, m, dst=mask)
    assert mask is not None  # MarkerColor has at least one range
    return mask


def clean_mask(mask: np.ndarray, settings: VisionSettings) -> np.ndarray:
    """Opening (removes speckle), then closing (fills pinholes) of a 0/255 mask."""
    k_open, k_close = _kernel(settings.open_px), _kernel(settings.close_px)
    if k_open is not None:
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, k_open)
    if k_close is not None:
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, k_close)
    return mask


def color_mask(hsv: np.ndarray, color: MarkerColor, settings: VisionSettings) -> np.ndarray:
    """The cleaned 0/255 mask of ``color`` in an HSV frame (OpenCV 8-bit HSV)."""
    return clean_mask(raw_mask(hsv, color), settings)


def _blob(contour: np.ndarray) -> Blob | None:
    """The blob of one contour; None for a degenerate (zero-area) contour."""
    m = cv2.moments(contour)
    area = m["m00"]
    if area <= 0.0:
        return None
    perimeter = cv2.arcLength(contour, True)
    circ = 4.0 * math.pi * area / (perimeter * perimeter) if perimeter > 0 else 0.0
    return Blob(m["m10"] / area, m["m01"] / area, area, min(circ, 1.0))


def _why_not(blob: Blob, settings: VisionSettings) -> str | None:
    """Why a blob is not a plausible marker; None when it is one."""
    if blob.area < settings.min_area_px:
        return f"area {blob.area:.0f} px^2 < min_area_px {settings.min_area_px:g}"
    if blob.area > settings.max_area_px:
        return f"area {blob.area:.0f} px^2 > max_area_px {settings.max_area_px:g}"
    if blob.circularity < settings.min_circularity:
        return (
            f"circularity {blob.circularity:.2f} < min_circularity "
            f"{settings.min_circularity:g} (touching markers?)"
        )
    return None


def _ordered(blobs: list[Blob]) -> tuple[Blob, ...]:
    """Blobs top to bottom, then left to right: an order that does not depend on windows."""
    return tuple(sorted(blobs, key=lambda b: (b.v, b.u)))


def _ordered_rejects(rejected: list[Rejected]) -> tuple[Rejected, ...]:
    """Rejected blobs in the same order as :func:`_ordered`."""
    return tuple(sorted(rejected, key=lambda r: (r.blob.v, r.blob.u)))


def blobs_in_mask(
    mask: np.ndarray, settings: VisionSettings, offset: tuple[int, int] = (0, 0)
) -> ColorBlobs:
    """Classify the external contours of a 0/255 mask into markers and rejected blobs.

    ``offset`` (u, v) is added to the centroids: the mask's origin in the full frame.
    """
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE, offset=offset)
    noise = _NOISE_FRACTION * settings.min_area_px
    good: list[Blob] = []
    bad: list[Rejected] = []
    for c in contours:
        blob = _blob(c)
        if blob is None or blob.area < noise:
            continue
        why = _why_not(blob, settings)
        if why is None:
            good.append(blob)
        else:
            bad.append(Rejected(blob, why))
    return ColorBlobs(_ordered(good), _ordered_rejects(bad))


def check_frame(frame_bgr: np.ndarray) -> None:
    """Raise ValueError unless the frame is a BGR uint8 image (h, w, 3)."""
    if frame_bgr.dtype != np.uint8 or frame_bgr.ndim != 3 or frame_bgr.shape[2] != 3:
        raise ValueError(
            f"expected a BGR uint8 frame (h, w, 3), got {frame_bgr.dtype} {frame_bgr.shape}"
        )


def to_hsv(frame_bgr: np.ndarray) -> np.ndarray:
    """The frame in OpenCV's 8-bit HSV (H 0..179)."""
    check_frame(frame_bgr)
    return cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2HSV)


def _gate(settings: VisionSettings, colors: list[str]) -> tuple[Hsv, Hsv]:
    """The loosest saturation and value box of the colors' ranges, any hue."""
    ranges = [r for c in colors for r in settings.colors[c].ranges]
    lo = (0, min(r.lo[1] for r in ranges), min(r.lo[2] for r in ranges))
    hi = (179, max(r.hi[1] for r in ranges), max(r.hi[2] for r in ranges))
    return lo, hi


def _overlap(a: Window, b: Window) -> bool:
    """True when two windows share a pixel."""
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def merge_windows(windows: list[Window]) -> list[Window]:
    """Union overlapping windows until none overlap, so no pixel is measured twice."""
    changed = True
    while changed:
        changed = False
        out: list[Window] = []
        for w in windows:
            for i, o in enumerate(out):
                if _overlap(w, o):
                    out[i] = (min(w[0], o[0]), min(w[1], o[1]), max(w[2], o[2]), max(w[3], o[3]))
                    changed = True
                    break
            else:
                out.append(w)
        windows = out
    return windows


def candidate_windows(
    frame_bgr: np.ndarray, settings: VisionSettings, colors: list[str]
) -> list[Window]:
    """Full-resolution windows (u0, v0, u1, v1) around every region some color could claim.

    Found at half resolution; each window is padded so that the full-resolution blob, its
    blurred rim and the morphology kernels fit inside it.
    """
    h, w = frame_bgr.shape[:2]
    small = cv2.resize(frame_bgr, (max(1, w // 2), max(1, h // 2)), interpolation=cv2.INTER_AREA)
    sx, sy = w / small.shape[1], h / small.shape[0]
    lo, hi = _gate(settings, colors)
    gate = cv2.inRange(cv2.cvtColor(small, cv2.COLOR_BGR2HSV), lo, hi)
    contours, _ = cv2.findContours(gate, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    pad = _PAD_PX + max(settings.open_px, settings.close_px)
    windows = []
    for c in contours:
        x, y, cw, ch = cv2.boundingRect(c)
        if cw * ch * sx * sy < _NOISE_FRACTION * settings.min_area_px:
            continue  # smaller than the noise floor even if every pixel of its box were set
        windows.append(
            (
                max(0, int(x * sx) - pad),
                max(0, int(y * sy) - pad),
                min(w, math.ceil((x + cw) * sx) + pad),
                min(h, math.ceil((y + ch) * sy) + pad),
            )
        )
    return merge_windows(windows)


def detect_markers(
    frame_bgr: np.ndarray, color: MarkerColor, settings: VisionSettings
) -> list[Blob]:
    """The plausible markers of one color in a BGR frame (full-frame reference path)."""
    return list(blobs_in_mask(color_mask(to_hsv(frame_bgr), color, settings), settings).blobs)


def used_colors(settings: VisionSettings) -> list[str]:
    """The color names some finger's pattern uses, sorted."""
    return sorted({c for f in settings.fingers.values() for c in f.colors})


def detect_all_full(frame_bgr: np.ndarray, settings: VisionSettings) -> dict[str, ColorBlobs]:
    """Every used color detected over the whole frame: the reference for :func:`detect_all`."""
    hsv = to_hsv(frame_bgr)
    return {
        c: blobs_in_mask(color_mask(hsv, settings.colors[c], settings), settings)
        for c in used_colors(settings)
    }


def detect_all(frame_bgr: np.ndarray, settings: VisionSettings) -> dict[str, ColorBlobs]:
    """Markers and rejected blobs of every used color (windowed; see the module docstring)."""
    check_frame(frame_bgr)
    colors = used_colors(settings)
    good: dict[str, list[Blob]] = {c: [] for c in colors}
    bad: dict[str, list[Rejected]] = {c: [] for c in colors}
    for u0, v0, u1, v1 in candidate_windows(frame_bgr, settings, colors):
        hsv = cv2.cvtColor(frame_bgr[v0:v1, u0:u1], cv2.COLOR_BGR2HSV)
        for c in colors:
            mask = raw_mask(hsv, settings.colors[c])
            if not cv2.countNonZero(mask):
                continue  # most windows hold one color: skip the others' morphology
            found = blobs_in_mask(clean_mask(mask, settings), settings, (u0, v0))
            good[c] += found.blobs
            bad[c] += found.rejected
    return {c: ColorBlobs(_ordered(good[c]), _ordered_rejects(bad[c])) for c in colors}
