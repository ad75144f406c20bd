"""``sglab vision``: bending from a recorded video, and an annotated snapshot of a live camera.

OpenCV (the ``[lab]`` extra) is imported only when a command runs, so that without it the
command says how to install it instead of failing on an import.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from softgrip_lab.devices.interfaces import FINGERS
from softgrip_lab.engine.rigfile import RigFile
from softgrip_lab.errors import ConfigError, DeviceError
from softgrip_lab.vision.config import VisionSettings

if TYPE_CHECKING:
    import cv2

    from softgrip_lab.vision.bending import FrameMeasurement

VIDEO_SUFFIXES = (".avi", ".mp4", ".mkv", ".mov")


def opencv() -> ModuleType:
    """The cv2 module; ConfigError with the install hint when OpenCV is not installed."""
    try:
        import cv2
    except ImportError as exc:
        raise ConfigError("sglab vision needs OpenCV: pip install 'softgrip-lab[lab]'") from exc
    return cv2


def vision_settings(rig: RigFile) -> VisionSettings:
    """The marker settings of the rig's camera entry, else the defaults (the renderer's colors)."""
    entry = rig.devices.bending.model_dump()
    return VisionSettings.model_validate(entry["vision"]) if "vision" in entry else VisionSettings()


def frames(video: Path) -> Iterator[np.ndarray]:
    """Every frame of a video file or image sequence, in order."""
    cv2 = opencv()
    api = cv2.CAP_IMAGES if "%" in video.name else cv2.CAP_ANY
    cap = cv2.VideoCapture(str(video), api)
    if not cap.isOpened():
        raise DeviceError(f"{video}: cannot open as a video or image sequence")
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
            self._writer = cv2.VideoWriter(str(self.out), cv2.VideoWriter_fourcc(*fourcc),
                                           self.fps, (w, h))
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


def measure_video(video: Path, rig: RigFile, out_csv: Path | None, overlay: Path | None,
                  fps: float) -> tuple[int, dict[str, int]]:
    """Measure every frame; write the CSV (and the overlay). Returns (frames, misses per finger)."""
    opencv()  # before any file is opened
    from softgrip_lab.vision.bending import measure_frame
    from softgrip_lab.vision.overlay import draw_overlay

    settings = vision_settings(rig)
    sink = OverlaySink(overlay, fps) if overlay is not None else None
    misses = dict.fromkeys(FINGERS, 0)
    handle = out_csv.open("w", newline="", encoding="utf-8") if out_csv else None
    writer = csv.writer(handle) if handle else None
    if writer:
        writer.writerow(["frame", "t_s", *(f"{f}_y_deg" for f in FINGERS),
                         *(f"{f}_reason" for f in FINGERS)])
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


def snapshot(rig: RigFile, out: Path) -> FrameMeasurement:
    """One annotated frame of the rig's live camera, written to ``out``."""
    from softgrip_lab.engine.clock import RealTimeClock
    from softgrip_lab.engine.rig import RigEnv, _make, scene_of  # the same assembly as a run

    cv2 = opencv()
    from softgrip_lab.vision.overlay import draw_overlay

    if rig.devices.bending.driver != "camera":
        raise ConfigError("vision snapshot: the rig's bending sensor is not a camera "
                          f"(devices.bending.driver = {rig.devices.bending.driver})")
    cam = _make("bending", rig.devices.bending, RigEnv(rig, RealTimeClock(), 0, scene_of(None)))
    try:
        frame, m = cam.snapshot()
    finally:
        cam.close()
    cv2.imwrite(str(out), draw_overlay(frame, m))
    return m


def describe(m: FrameMeasurement) -> list[str]:
    """One line per finger: its bending or why there is none."""
    values, reasons = m.bending(), m.reasons()
    return [f"{f}: {values[f]:.2f} deg" if values.get(f) is not None and not math.isnan(values[f])
            else f"{f}: no value ({reasons.get(f)})" for f in FINGERS]
