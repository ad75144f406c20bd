"""``sglab run --record-video`` on the twin with direct bending: a camera that only watches.

The bending the controllers see stays the twin's own (:class:`~softgrip_lab.sim.SimBending`);
each tick, the bending that sensor returned is drawn into a frame (:mod:`.render`, with its own
random generator, never the world's) and appended to ``trials/NNN/camera.avi``. Recording is
thus an observer: the same seed gives the same samples with and without it. (With
``bending_source: rendered`` the rendered frames are the measurement; they are recorded as they
are measured.)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from softgrip_lab.core.errors import DeviceError
from softgrip_lab.sim.env import SimEnv
from softgrip_lab.sim.render import RenderScene, render_frame


class RecordedBending:
    """A bending sensor passed through unchanged, whose every reading is also filmed."""

    def __init__(
        self,
        sensor: Any,
        world: Any,
        scene: RenderScene,
        rng: np.random.Generator,
        path: Path,
        fps: float,
    ) -> None:
        self._sensor, self._world, self._scene, self._rng = sensor, world, scene, rng
        self._video: cv2.VideoWriter | None = cv2.VideoWriter(
            str(path),
            cv2.VideoWriter.fourcc(*"MJPG"),
            fps,
            (scene.camera.width, scene.camera.height),
        )
        if not self._video.isOpened():
            raise DeviceError(f"cannot record the rendered camera to {path}")

    def read_bending(self) -> Mapping[str, float | None]:
        """The sensor's reading, unchanged; its frame goes to the video."""
        values = self._sensor.read_bending()
        if self._video is not None:
            scene = self._scene
            if scene.cylinder_mm is not None:  # the object may slide or ride on the arm
                x, y = self._world.object_position()
                scene = replace(scene, cylinder_mm=(x, y, scene.cylinder_mm[2]))
            shown = {f: y for f, y in values.items() if y is not None}
            self._video.write(render_frame(shown, scene, self._rng))
        return values

    def __getattr__(self, name: str) -> Any:
        return getattr(self._sensor, name)  # fault injection and the rest reach the sensor

    def close(self) -> None:
        """Finish the video, then close the sensor (idempotent)."""
        if self._video is not None:
            self._video.release()
            self._video = None
        self._sensor.close()


_RECORD_SEED_TAG = 0x5EE1CB  # the video's own noise stream, apart from the twin's and the camera's


def recorded(sensor: Any, env: SimEnv) -> RecordedBending:
    """The twin's bending ``sensor`` filmed into ``<env.record_dir>/camera.avi`` at 1/Ts."""
    from softgrip_lab.sim.render import scene_from_params

    if env.record_dir is None:  # the assembly films only for --record-video
        raise ValueError("recorded(): the env has no record_dir to write camera.avi into")
    obj = env.scene
    scene = scene_from_params(
        env.rig.sim, (obj.x_mm, obj.y_mm, obj.radius_mm) if obj.present else None
    )
    rng = np.random.default_rng(np.random.SeedSequence([int(env.seed) % 2**63, _RECORD_SEED_TAG]))
    return RecordedBending(
        sensor, env.world(), scene, rng, env.record_dir / "camera.avi", 1.0 / env.rig.Ts_s
    )
