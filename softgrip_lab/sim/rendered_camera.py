"""The twin seen through a camera: ``sim_camera`` renders the simulated fingers, then measures.

The frames are measured exactly as a real camera's are (:mod:`softgrip_lab.devices.camera`), so
the simulated loop carries the tracker's noise, blur and misses.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from softgrip_lab.core.errors import DeviceError
from softgrip_lab.devices.camera import measure_frame, opencv
from softgrip_lab.devices.driver_registry import register_driver
from softgrip_lab.sim.env import SimEnv
from softgrip_lab.vision.config import SimCameraBendingSpec, VisionSettings, parse_spec

if TYPE_CHECKING:  # OpenCV and the renderer (which needs it) load when the driver is built
    import cv2

    from softgrip_lab.sim.render import RenderScene
    from softgrip_lab.vision.bending import FrameMeasurement

_RENDER_SEED_TAG = 0x5EE1CA  # separates the rendered camera's noise stream from the twin's


class RenderedBending:
    """BendingSensor of the twin seen through a rendered camera: render, then measure."""

    def __init__(
        self,
        world: Any,
        scene: RenderScene,
        vision: VisionSettings,
        rng: np.random.Generator,
        record_to: Path | None = None,
        fps: float = 10.0,
    ) -> None:
        self._world, self.scene, self.vision, self._rng = world, scene, vision, rng
        self._cached: tuple[int, np.ndarray, FrameMeasurement] | None = None
        self._video: cv2.VideoWriter | None = None
        if record_to is not None:  # MJPG .avi: readable by cv2.VideoCapture everywhere
            cv2 = opencv()
            self._video = cv2.VideoWriter(
                str(record_to),
                cv2.VideoWriter_fourcc(*"MJPG"),
                fps,
                (scene.camera.width, scene.camera.height),
            )
            if not self._video.isOpened():
                raise DeviceError(f"cannot record the rendered camera to {record_to}")

    def _current(self) -> tuple[np.ndarray, FrameMeasurement]:
        """The frame and measurement of the world's current sample (rendered once per sample)."""
        truth = self._world.truth()
        if self._cached is None or self._cached[0] != truth.sample:
            y = {name: f.y_seen_deg for name, f in truth.fingers.items()}
            scene = self.scene
            if scene.cylinder_mm is not None:  # the object may slide or ride on the arm
                scene = replace(scene, cylinder_mm=(*truth.object_mm, scene.cylinder_mm[2]))
            from softgrip_lab.sim.render import render_frame

            frame = render_frame(y, scene, self._rng)
            self._cached = (truth.sample, frame, measure_frame(frame, self.vision))
            if self._video is not None:
                self._video.write(frame)
        return self._cached[1], self._cached[2]

    def read_bending(self) -> Mapping[str, float | None]:
        """y per finger (deg) measured on this sample's rendered frame."""
        return self._current()[1].bending()

    def snapshot(self, timeout_s: float = 0.0) -> tuple[np.ndarray, FrameMeasurement]:
        """This sample's rendered frame and its measurement."""
        frame, m = self._current()
        return frame.copy(), m

    def close(self) -> None:
        """Finish the recording, if any (idempotent)."""
        if self._video is not None:
            self._video.release()
            self._video = None


@register_driver("bending", "sim_camera")
def sim_camera_bending(spec: dict[str, Any], env: SimEnv) -> RenderedBending:
    """Bending of the simulated fingers measured on rendered frames (noise and blur)."""
    cfg = parse_spec(SimCameraBendingSpec, spec, "devices.bending")
    opencv()  # the install hint before anything renders
    from softgrip_lab.sim.render import scene_from_params

    obj = env.scene
    cylinder = (obj.x_mm, obj.y_mm, obj.radius_mm) if obj.present else None
    scene = scene_from_params(
        env.rig.sim, cylinder, noise_sigma=cfg.noise_sigma, blur_sigma_px=cfg.blur_sigma_px
    )
    seed = np.random.SeedSequence([int(env.seed) % 2**63, _RENDER_SEED_TAG])
    record = env.record_dir
    return RenderedBending(
        env.world(),
        scene,
        cfg.vision,
        np.random.default_rng(seed),
        record_to=None if record is None else Path(record) / "camera.avi",
        fps=1.0 / env.rig.Ts_s,
    )
