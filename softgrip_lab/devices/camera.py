"""Bending from a camera: OpenCV capture on a grab thread, marker tracking on the newest frame.

Drivers (rig file ``devices.bending``):

* ``camera``: a device index or path, a video file or an image sequence (``frame_%04d.png``).
  A daemon thread reads frames continuously and keeps only the newest with its monotonic
  timestamp, so a control tick never waits for the camera. A frame older than ``max_age_s`` is
  stale: its bending is missing (None). At the end of a file the thread stops, ``eof`` turns
  true and every later reading is missing.

The twin's ``sim_camera`` driver, which measures rendered frames the same way, is in
:mod:`softgrip_lab.sim.rendered_camera`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from softgrip_lab.core.errors import DeviceError
from softgrip_lab.core.extras import optional_module
from softgrip_lab.core.names import FINGERS
from softgrip_lab.devices.driver_registry import DriverEnv, register_driver
from softgrip_lab.vision.config import (
    CameraBendingSpec,
    CameraSettings,
    VisionSettings,
    parse_spec,
)

if TYPE_CHECKING:  # OpenCV and what needs it are imported when a camera driver is built
    import cv2

    from softgrip_lab.vision.bending import FrameMeasurement

Clock = Callable[[], float]
_JOIN_TIMEOUT_S = 2.0  # how long close() waits for a grab blocked in the camera driver


def opencv() -> ModuleType:
    """The cv2 module; ConfigError with the install hint when OpenCV is not installed."""
    return optional_module(
        "cv2", "devices.bending: the camera drivers need OpenCV: pip install 'softgrip-lab[lab]'"
    )


def measure_frame(frame: np.ndarray, vision: VisionSettings) -> FrameMeasurement:
    """:func:`softgrip_lab.vision.bending.measure_frame` (imported on first use: OpenCV)."""
    from softgrip_lab.vision.bending import measure_frame as measure

    return measure(frame, vision)


@dataclass(frozen=True, slots=True)
class Source:
    """A camera source: its kind, what to hand to OpenCV, and how messages name it."""

    kind: Literal["device", "file", "sequence"]
    target: int | str
    label: str


def classify_source(source: int | str) -> Source:
    """Device index (or its digits) or ``/dev/...`` path, image-sequence pattern, or video file."""
    if isinstance(source, int) or source.isdigit():  # "0" from a command line is an index
        return Source("device", int(source), f"camera {source}")
    if source.startswith("/dev/"):
        return Source("device", source, f"camera {source}")
    if "%" in source:
        return Source("sequence", source, f"image sequence {source}")
    return Source("file", source, f"video file {source}")


def _open_failure(src: Source) -> str:
    """The message for a source OpenCV could not open."""
    if src.kind == "device":
        return f"{src.label}: no such device or it is busy"
    if src.kind == "sequence":
        return f"{src.label}: cannot open (no readable image matches the pattern)"
    if not Path(str(src.target)).exists():
        return f"{src.label}: cannot open (no such file)"
    return f"{src.label}: cannot open (not a video OpenCV can decode)"


def open_capture(settings: CameraSettings) -> tuple[cv2.VideoCapture, Source]:
    """Open the source and request the configured size, rate and pixel format (devices only)."""
    cv2 = opencv()
    src = classify_source(settings.source)
    try:
        if src.kind == "sequence":
            cap = cv2.VideoCapture(str(src.target), cv2.CAP_IMAGES)
        else:
            cap = cv2.VideoCapture(src.target)
    except cv2.error as exc:
        raise DeviceError(f"{src.label}: cannot open ({exc})") from exc
    if not cap.isOpened():
        cap.release()
        raise DeviceError(_open_failure(src))
    if src.kind == "device":
        if settings.fourcc is not None:
            cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter.fourcc(*settings.fourcc))
        cap.set(cv2.CAP_PROP_FRAME_WIDTH, settings.width)
        cap.set(cv2.CAP_PROP_FRAME_HEIGHT, settings.height)
        cap.set(cv2.CAP_PROP_FPS, settings.fps)
        cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # the newest frame, not one queued in the driver
    return cap, src


class FrameGrabber:
    """Reads frames on a daemon thread and keeps the newest (frame, timestamp, index)."""

    def __init__(
        self, cap: cv2.VideoCapture, source: Source, period_s: float, clock: Clock = time.monotonic
    ) -> None:
        self._cap, self.source, self._period, self._clock = cap, source, period_s, clock
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._newest: tuple[np.ndarray, float, int] | None = None
        self.frames_read = 0
        self.ended = False  # the thread will read no more frames (end, failure or stop)
        self.eof = False
        self.last_error: str | None = None
        self._thread = threading.Thread(target=self._run, name=f"grab {source.label}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        """Grab until stopped, the source ends or a read fails; the thread owns the capture."""
        try:
            self._grab_loop()
        finally:
            self._cap.release()

    def _grab_loop(self) -> None:
        """Read frames, paced at the period for files, and publish each as the newest."""
        cv2 = opencv()
        t_next = self._clock()
        while not self._stop.is_set():
            if self._period > 0.0:  # a file would otherwise play at disk speed
                if self._stop.wait(max(0.0, t_next - self._clock())):
                    return
                t_next = max(t_next + self._period, self._clock() - self._period)
            try:
                ok, frame = self._cap.read()
            except cv2.error as exc:  # a broken stream: report it as a failed read
                ok, frame, self.last_error = False, None, f"{self.source.label}: {exc}"
            if not ok or frame is None:
                self._finish()
                return
            with self._cond:
                self.frames_read += 1
                self._newest = (frame, self._clock(), self.frames_read)
                self._cond.notify_all()

    def _finish(self) -> None:
        """Record why grabbing ended: end of a file or sequence, or a device that failed."""
        with self._cond:
            self.ended = True
            if self.source.kind == "device":
                self.last_error = self.last_error or (
                    f"{self.source.label}: read failed after {self.frames_read} frames "
                    "(unplugged or busy?)"
                )
            else:
                self.eof = True
                self.last_error = self.last_error or (
                    f"{self.source.label}: end of input after {self.frames_read} frames"
                )
            self._cond.notify_all()

    @property
    def running(self) -> bool:
        """True while the thread grabs frames."""
        return not (self.ended or self._stop.is_set())

    def newest(self) -> tuple[np.ndarray, float, int] | None:
        """The newest (frame, monotonic timestamp, 1-based index), or None before the first."""
        with self._cond:
            return self._newest

    def wait_for(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """Wait until ``predicate()`` holds (checked on every frame and at the end)."""
        with self._cond:
            return (
                self._cond.wait_for(lambda: predicate() or not self.running, timeout_s)
                and predicate()
            )

    def stop(self) -> None:
        """Stop the thread; it releases the capture on its way out."""
        with self._cond:
            self._stop.set()
            self._cond.notify_all()
        # a read blocked in the camera driver returns within a frame or two; the thread then
        # releases the capture itself (releasing under a blocked read could crash OpenCV)
        self._thread.join(_JOIN_TIMEOUT_S)


class CameraBending:
    """BendingSensor on a camera: the newest fresh frame's marker bending per finger."""

    def __init__(
        self,
        camera: CameraSettings,
        vision: VisionSettings | None = None,
        clock: Clock = time.monotonic,
    ) -> None:
        self.camera, self.vision = camera, vision or VisionSettings()
        self._clock = clock
        t0 = time.monotonic()
        cap, src = open_capture(camera)
        self.open_s = time.monotonic() - t0
        """How long opening the source took (s)."""
        pace = src.kind != "device" and camera.realtime
        self._grabber = FrameGrabber(cap, src, 1.0 / camera.fps if pace else 0.0, clock)
        self._lock = threading.Lock()
        self._cached: tuple[int, FrameMeasurement] | None = None
        self.missing_reason: str | None = "no frame yet"

    @property
    def eof(self) -> bool:
        """True once a file or image sequence has ended."""
        return self._grabber.eof

    @property
    def first_frame_timeout_s(self) -> float:
        """How long a first frame may take: ``max_age_s`` plus the time the source took to open
        (a device slow to open is slow to stream too)."""
        return self.camera.max_age_s + self.open_s

    @property
    def last_error(self) -> str | None:
        """Why grabbing stopped (end of input, failed read), if it did."""
        return self._grabber.last_error

    @property
    def frames_read(self) -> int:
        """Frames grabbed so far."""
        return self._grabber.frames_read

    def wait_frames(self, n: int, timeout_s: float) -> bool:
        """Wait until ``n`` frames were grabbed; False on timeout or an earlier end."""
        return self._grabber.wait_for(lambda: self._grabber.frames_read >= n, timeout_s)

    def _measure(self, frame: np.ndarray, index: int) -> FrameMeasurement:
        """The frame's measurement, computed once per frame."""
        with self._lock:
            if self._cached is None or self._cached[0] != index:
                self._cached = (index, measure_frame(frame, self.vision))
            return self._cached[1]

    def measurement(self) -> FrameMeasurement | None:
        """The newest frame's measurement if it is fresh; else None and ``missing_reason``."""
        newest = self._grabber.newest()
        if not self._grabber.running:  # ended or closed: the newest frame will only age
            self.missing_reason = (
                self._grabber.last_error or f"{self._grabber.source.label}: closed"
            )
            return None
        if newest is None:
            self.missing_reason = "no frame yet"
            return None
        frame, t_s, index = newest
        age = self._clock() - t_s
        if age > self.camera.max_age_s:
            self.missing_reason = (
                f"stale: newest frame is {age:.3f} s old (max_age_s {self.camera.max_age_s:g})"
            )
            return None
        m = self._measure(frame, index)
        self.missing_reason = "; ".join(m.reasons().values()) or None
        return m

    def read_bending(self) -> Mapping[str, float | None]:
        """y per finger (deg); None for a finger without markers, or all on a stale frame."""
        m = self.measurement()
        out: dict[str, float | None] = dict.fromkeys(FINGERS)
        if m is not None:
            out.update(m.bending())
        return out

    def snapshot(self, timeout_s: float = 2.0) -> tuple[np.ndarray, FrameMeasurement]:
        """The newest frame (waiting up to ``timeout_s`` for a first) and its measurement."""
        self._grabber.wait_for(lambda: self._grabber.newest() is not None, timeout_s)
        newest = self._grabber.newest()
        if newest is None:
            why = (
                self._grabber.last_error
                or f"{self._grabber.source.label}: no frame within {timeout_s:.3g} s"
            )
            raise DeviceError(why)
        frame, _, index = newest
        return frame.copy(), self._measure(frame, index)

    def close(self) -> None:
        """Stop grabbing and release the camera (idempotent)."""
        self._grabber.stop()


@register_driver("bending", "camera")
def camera_bending(spec: dict[str, Any], env: DriverEnv) -> CameraBending:
    """Bending from a camera, a video file or an image sequence (``camera:``, ``vision:``)."""
    cfg = parse_spec(CameraBendingSpec, spec, "devices.bending")
    opencv()  # the install hint before anything opens
    return CameraBending(cfg.camera, cfg.vision)
