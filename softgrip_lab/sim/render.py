"""Synthetic camera frames of the gripper, seen from above, for the simulated loop and the tests.

Each finger is drawn as the twin's constant-curvature arc (:mod:`softgrip_lab.sim.geometry`) bent
to the marker angle y, with round stickers at the twin's marker arc lengths; so the markers' pixel
positions follow the finger geometry and the bending is only recovered by measuring them.

Camera model: orthographic top view, ``px_per_mm`` pixels per millimetre, the rig point
``center_mm`` on the image centre, rig +X to the image's right (F1 on the right), rig +Y up the
image (the fingers point up from their bases). Pixel coordinates are OpenCV's: (u, v), u to the
right, v down, the centre of pixel (0, 0) at (0, 0).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import lru_cache

import cv2
import numpy as np

from softgrip_lab.sim.geometry import FingerGeometry, arc_points, theta_from_marker
from softgrip_lab.sim.params import SimParams

Bgr = tuple[int, int, int]
_SHIFT = 4  # cv2 drawing with 1/16 px sub-pixel coordinates
_BODY_POINTS = 65  # polyline vertices along a finger's centre line


@dataclass(frozen=True, slots=True)
class CameraModel:
    """Orthographic top-view camera: scale, the rig point on the image centre, frame size."""

    px_per_mm: float = 3.0
    center_mm: tuple[float, float] = (0.0, 113.0)
    width: int = 640
    height: int = 480

    def to_px(self, xy_mm: np.ndarray) -> np.ndarray:
        """Rig points (n, 2) in mm -> pixel coordinates (n, 2) as (u, v)."""
        xy = np.asarray(xy_mm, dtype=float)
        u = (self.width - 1) / 2.0 + self.px_per_mm * (xy[..., 0] - self.center_mm[0])
        v = (self.height - 1) / 2.0 - self.px_per_mm * (xy[..., 1] - self.center_mm[1])
        return np.stack([u, v], axis=-1)


@dataclass(frozen=True, slots=True)
class RenderFinger:
    """One finger as drawn: its geometry, marker arc lengths (mm) and marker colors (BGR)."""

    geometry: FingerGeometry
    marker_s_mm: tuple[float, float, float]
    marker_bgr: tuple[Bgr, Bgr, Bgr]


def _default_fingers() -> dict[str, RenderFinger]:
    return fingers_from_params(SimParams())


@dataclass(frozen=True, slots=True)
class RenderScene:
    """Everything a frame shows besides the bending: camera, fingers, object, light, noise."""

    camera: CameraModel = field(default_factory=CameraModel)
    fingers: Mapping[str, RenderFinger] = field(default_factory=_default_fingers)
    marker_radius_mm: float = 4.0
    body_bgr: Bgr = (200, 214, 226)
    background_bgr: Bgr = (70, 74, 78)
    cylinder_mm: tuple[float, float, float] | None = None  # (x, y, radius)
    cylinder_bgr: Bgr = (176, 178, 172)
    light: tuple[float, float] = (0.6, 1.0)  # gain at the darkest and brightest corner
    blur_sigma_px: float = 1.0
    noise_sigma: float = 3.0  # sensor noise std (8-bit DN)

    def with_markers(self, finger: str, bgr: tuple[Bgr, Bgr, Bgr]) -> RenderScene:
        """This scene with one finger's marker colors replaced."""
        fingers = dict(self.fingers)
        fingers[finger] = replace(fingers[finger], marker_bgr=bgr)
        return replace(self, fingers=fingers)


DEFAULT_MARKER_BGR: dict[str, tuple[Bgr, Bgr, Bgr]] = {
    "F1": ((40, 40, 210), (30, 200, 230), (40, 40, 210)),  # red, yellow, red
    "F2": ((200, 90, 30), (60, 170, 40), (200, 90, 30)),  # blue, green, blue
}
"""Sticker colors of the default scene; they match the default ``VisionSettings``."""


def fingers_from_params(params: SimParams) -> dict[str, RenderFinger]:
    """The twin's fingers (geometry and marker arc lengths) with the default sticker colors."""
    out: dict[str, RenderFinger] = {}
    for name, p in params.fingers.items():
        s = tuple(p.marker_s0_mm + k * p.marker_spacing_mm for k in range(3))
        out[name] = RenderFinger(
            FingerGeometry.from_params(name, p),
            s,  # type: ignore[arg-type]
            DEFAULT_MARKER_BGR[name],
        )
    return out


def scene_from_params(
    params: SimParams, cylinder_mm: tuple[float, float, float] | None = None, **overrides: object
) -> RenderScene:
    """A scene with the twin's finger geometry, an optional cylinder and other overrides."""
    return replace(
        RenderScene(fingers=fingers_from_params(params), cylinder_mm=cylinder_mm),
        **overrides,  # type: ignore[arg-type]
    )


def finger_points_mm(finger: RenderFinger, y_deg: float, s_mm: np.ndarray) -> np.ndarray:
    """Rig points (n, 2) at arc lengths ``s_mm`` of a finger whose markers subtend ``y_deg``."""
    return arc_points(finger.geometry, theta_from_marker(finger.geometry, y_deg), s_mm)


def marker_pixels(y_deg: Mapping[str, float], scene: RenderScene) -> dict[str, np.ndarray]:
    """True marker centres (3, 2) in pixels per finger, base to tip: the renderer's ground truth."""
    return {
        name: scene.camera.to_px(finger_points_mm(f, y_deg[name], np.array(f.marker_s_mm)))
        for name, f in scene.fingers.items()
        if name in y_deg
    }


def _fixed(px: np.ndarray) -> np.ndarray:
    """Pixel coordinates as cv2's fixed-point integers (``_SHIFT`` fractional bits)."""
    return np.round(np.asarray(px) * (1 << _SHIFT)).astype(np.int32)


def _draw_scene(y_deg: Mapping[str, float], scene: RenderScene) -> np.ndarray:
    """The noise-free, evenly lit frame: background, cylinder, finger bodies, then stickers."""
    cam = scene.camera
    img = np.empty((cam.height, cam.width, 3), np.uint8)
    img[:] = scene.background_bgr
    ppm = cam.px_per_mm
    if scene.cylinder_mm is not None:
        x, y, r = scene.cylinder_mm
        c = _fixed(cam.to_px(np.array([x, y])))
        cv2.circle(
            img,
            (int(c[0]), int(c[1])),
            round(r * ppm * (1 << _SHIFT)),
            scene.cylinder_bgr,
            -1,
            cv2.LINE_AA,
            _SHIFT,
        )
    for name, f in scene.fingers.items():
        if name in y_deg:
            s = np.linspace(0.0, f.geometry.length_mm, _BODY_POINTS)
            line = _fixed(cam.to_px(finger_points_mm(f, y_deg[name], s)))
            width = max(1, round(2.0 * f.geometry.half_thickness_mm * ppm))
            cv2.polylines(
                img, [line.reshape(-1, 1, 2)], False, scene.body_bgr, width, cv2.LINE_AA, _SHIFT
            )
    radius = round(scene.marker_radius_mm * ppm * (1 << _SHIFT))
    for name, centres in marker_pixels(y_deg, scene).items():
        for c, bgr in zip(_fixed(centres), scene.fingers[name].marker_bgr):
            cv2.circle(img, (int(c[0]), int(c[1])), radius, bgr, -1, cv2.LINE_AA, _SHIFT)
    return img


@lru_cache(maxsize=8)
def _light_gain(width: int, height: int, lo: float, hi: float) -> np.ndarray:
    """Uneven illumination: a diagonal gradient from ``lo`` to ``hi``, float32 (h, w, 3)."""
    u = np.linspace(0.0, 1.0, width, dtype=np.float32)
    v = np.linspace(0.0, 1.0, height, dtype=np.float32)
    ramp = lo + (hi - lo) * (0.6 * u[None, :] + 0.4 * v[:, None])
    gain = np.repeat(ramp[:, :, None], 3, axis=2).astype(np.float32)
    gain.flags.writeable = False  # shared by every frame of the scene
    return gain


def _sensor_noise(shape: tuple[int, ...], sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise (float32) drawn by OpenCV's RNG, seeded from ``rng`` (deterministic)."""
    noise = np.empty(shape, np.float32)
    # cv2.randn is several times faster than numpy's normal on a full frame; its RNG is
    # per thread, and seeding it from rng on every frame keeps frames reproducible
    cv2.setRNGSeed(int(rng.integers(1, 2**31)))
    # one channel: all get sigma. The stub types mean and stddev as arrays, but OpenCV takes a
    # float there as a Scalar (its documented InputArray conversion).
    cv2.randn(noise.reshape(shape[0], -1), 0.0, float(sigma))  # type: ignore[call-overload]
    return noise


def render_frame(
    y_deg: Mapping[str, float], scene: RenderScene, rng: np.random.Generator
) -> np.ndarray:
    """A BGR uint8 frame (height, width, 3) of the fingers bent to ``y_deg`` (deg per finger).

    Fingers missing from ``y_deg`` are not drawn. Deterministic for a given ``rng`` state.
    """
    cam = scene.camera
    gain = _light_gain(cam.width, cam.height, *scene.light)
    img = cv2.multiply(_draw_scene(y_deg, scene), gain, dtype=cv2.CV_32F)
    if scene.blur_sigma_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), scene.blur_sigma_px)
    if scene.noise_sigma > 0:
        img = cv2.add(img, _sensor_noise(img.shape, scene.noise_sigma, rng))
    # saturating round to uint8; the max keeps convertScaleAbs's absolute value a no-op
    return cv2.convertScaleAbs(cv2.max(img, 0.0))
