"""Bending per frame per finger from a recorded video or image sequence, with an overlay.

OpenCV (the ``[lab]`` extra) is imported only when a function runs, so that without it the
caller gets the install hint instead of an ImportError.
"""

from __future__ import annotations

import csv
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.core.extras import optional_module
from softgrip_lab.core.names import FINGERS
from softgrip_lab.vision.config import VisionSettings

if TYPE_CHECKING:
    import cv2

    from softgrip_lab.vision.bending import FrameMeasurement

VIDEO_SUFFIXES = (".avi", ".mp4", ".mkv", ".mov")


def opencv() -> ModuleType:
    """The cv2 module; ConfigError with the install hint when OpenCV is not installed."""
    return optional_module("cv2", "sglab vision needs OpenCV: pip install 'softgrip-lab[lab]'")


def frames(video: Path) -> Iterator[np.ndarray]:
    """Every frame of a video file or image sequence, in order."""
    cv2 = opencv()
    api = cv2.CAP_IMAGES if "%" in video.name else cv2.CAP_ANY
    cap = cv2.VideoCapture(str(video), api)
    if not cap.isOpened():
        raise ConfigError(f"{video}: cannot open as a video or image sequence")
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                return
            yield frame
    finally:
        cap.release()


class OverlaySink:
    """Annotated frames into a video file (by suffix) or numbered PNGs in a folder."""

    def __init__(self, out: Path, fps: float) -> None:
        self._cv2 = opencv()
        self.out, self.fps = out, fps
        self._writer: cv2.VideoWriter | None = None
        if out.suffix.lower() not in VIDEO_SUFFIXES:
            out.mkdir(parents=True, exist_ok=True)

    def write(self, index: int, frame: np.ndarray) -> None:
        """Add one annotated frame."""
        cv2 = self._cv2
        if self.out.suffix.lower() not in VIDEO_SUFFIXES:
            cv2.imwrite(str(self.out / f"frame_{index:05d}.png"), frame)
            return
        if self._writer is None:
            fourcc = "mp4v" if self.out.suffix.lower() == ".mp4" else "MJPG"
            h, w = frame.shape[:2]
            self._writer = cv2.VideoWriter(
                str(self.out), cv2.VideoWriter_fourcc(*fourcc), self.fps, (w, h)
            )
        self._writer.write(frame)

    def close(self) -> None:
        """Finish the video file."""
        if self._writer is not None:
            self._writer.release()


def _row(index: int, t_s: float, m: FrameMeasurement) -> list[object]:
    values, reasons = m.bending(), m.reasons()
    row: list[object] = [index, round(t_s, 6)]
    row += ["" if values.get(f) is None else values[f] for f in FINGERS]
    row += [reasons.get(f) or "" for f in FINGERS]
    return row


def measure_video(
    video: Path, settings: VisionSettings, out_csv: Path | None, overlay: Path | None, fps: float
) -> tuple[int, dict[str, int]]:
    """Measure every frame; write the CSV (and the overlay). Returns (frames, misses per finger)."""
    opencv()  # before any file is opened
    from softgrip_lab.vision.bending import measure_frame
    from softgrip_lab.vision.overlay import draw_overlay

    sink = OverlaySink(overlay, fps) if overlay is not None else None
    misses = dict.fromkeys(FINGERS, 0)
    handle = out_csv.open("w", newline="", encoding="utf-8") if out_csv else None
    writer = csv.writer(handle) if handle else None
    if writer:
        writer.writerow(
            ["frame", "t_s", *(f"{f}_y_deg" for f in FINGERS), *(f"{f}_reason" for f in FINGERS)]
        )
    n = 0
    try:
        for n, frame in enumerate(frames(video), start=1):
            m = measure_frame(frame, settings)
            for f, v in m.bending().items():
                misses[f] += v is None
            if writer:
                writer.writerow(_row(n - 1, (n - 1) / fps, m))
            if sink:
                sink.write(n - 1, draw_overlay(frame, m))
    finally:
        if handle:
            handle.close()
        if sink:
            sink.close()
    if n == 0:
        raise ConfigError(f"{video}: no frames")
    return n, misses
