"""Draw a frame's measurement over it: markers, fitted circles, and y (or why not) per finger."""

from __future__ import annotations

import cv2
import numpy as np

from softgrip_lab.vision.bending import FingerMeasurement, FrameMeasurement

Bgr = tuple[int, int, int]
_GOOD: Bgr = (60, 220, 60)
_BAD: Bgr = (40, 40, 255)
_REJECTED: Bgr = (0, 160, 255)
_TEXT_SCALE = 0.5
_MAX_REASON_CHARS = 90  # a reason line longer than this is cut: the frame is 640 px wide


def _pt(p: tuple[float, float]) -> tuple[int, int]:
    """A pixel point rounded for drawing."""
    return (round(p[0]), round(p[1]))


def _draw_finger(img: np.ndarray, m: FingerMeasurement) -> None:
    """Marker crosses, the fitted circle, its centre and the spokes r_k of one finger."""
    color = _GOOD if m.y_deg is not None else _BAD
    for p in m.points_px:
        cv2.drawMarker(img, _pt(p), color, cv2.MARKER_CROSS, 14, 1, cv2.LINE_AA)
    if m.center_px is not None and m.radius_px is not None and m.radius_px < 1e5:
        cv2.circle(img, _pt(m.center_px), round(m.radius_px), color, 1, cv2.LINE_AA)
        for p in m.points_px:
            cv2.line(img, _pt(m.center_px), _pt(p), color, 1, cv2.LINE_AA)
    elif m.y_deg is not None and len(m.points_px) == 3:  # collinear: the line is the fit
        ends = sorted(m.points_px)
        cv2.line(img, _pt(ends[0]), _pt(ends[-1]), color, 1, cv2.LINE_AA)


def _label(m: FingerMeasurement) -> str:
    """The text line of one finger."""
    if m.y_deg is not None:
        return f"{m.finger}: y = {m.y_deg:.2f} deg"
    reason = m.reason or "no value"
    if reason.startswith(f"{m.finger}: "):
        reason = reason[len(m.finger) + 2 :]
    return f"{m.finger}: -- {reason}"[:_MAX_REASON_CHARS]


def draw_overlay(frame: np.ndarray, measurement: FrameMeasurement) -> np.ndarray:
    """A copy of the BGR frame with the blobs, each finger's fit and its y drawn on it."""
    img = frame.copy()
    for seen in measurement.blobs.values():
        for r in seen.rejected:
            cv2.drawMarker(
                img, _pt(r.blob.centroid), _REJECTED, cv2.MARKER_TILTED_CROSS, 12, 1, cv2.LINE_AA
            )
    for i, m in enumerate(measurement.fingers.values()):
        _draw_finger(img, m)
        _text(img, _label(m), (8, 20 + 20 * i), _GOOD if m.y_deg is not None else _BAD)
    return img


def _text(img: np.ndarray, text: str, org: tuple[int, int], color: Bgr) -> None:
    """One line of text on a dark box, readable on any background."""
    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, _TEXT_SCALE, 1)
    cv2.rectangle(
        img, (org[0] - 3, org[1] - h - 4), (org[0] + w + 3, org[1] + base + 1), (0, 0, 0), -1
    )
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, _TEXT_SCALE, color, 1, cv2.LINE_AA)
