"""``sglab vision``: bending from a recorded video, and an annotated snapshot of a live camera.

OpenCV (the ``[lab]`` extra) is imported only when a command runs, so that without it the
command says how to install it instead of failing on an import.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import click

from softgrip_lab.cli.common import FILE, rig_file
from softgrip_lab.core.errors import ConfigError

if TYPE_CHECKING:
    from softgrip_lab.rig.rigfile import RigFile
    from softgrip_lab.vision.bending import FrameMeasurement
    from softgrip_lab.vision.config import VisionSettings


@click.group("vision")
def command() -> None:
    """Marker tracking on recorded video or a live camera."""


@command.command("measure")
@click.argument("video", type=FILE)
@click.option(
    "--rig",
    type=FILE,
    default=None,
    help="Rig file whose marker settings to use (default: the twin's colors).",
)
@click.option(
    "--out",
    type=FILE,
    default=None,
    help="CSV of bending per frame per finger (default: VIDEO with .csv).",
)
@click.option(
    "--overlay",
    type=click.Path(path_type=Path),
    default=None,
    help="Annotated frames: a video (.mp4/.avi) or a folder of PNGs.",
)
@click.option(
    "--fps",
    type=float,
    default=10.0,
    show_default=True,
    help="Frame rate of the video (for t_s and the overlay video).",
)
def measure(
    video: Path, rig: Path | None, out: Path | None, overlay: Path | None, fps: float
) -> None:
    """Bending per frame per finger from a recorded video or image sequence (frame_%04d.png)."""
    from softgrip_lab.vision.video import measure_video

    settings = vision_settings(rig_file(rig))
    out = out or video.with_suffix(".csv")
    n, misses = measure_video(video, settings, out, overlay, fps)
    gaps = ", ".join(f"{f} missing in {k}" for f, k in misses.items())
    click.echo(f"{n} frames measured ({gaps})", err=True)
    click.echo(str(out))


@command.command("snapshot")
@click.option(
    "--rig",
    type=FILE,
    required=True,
    help="Rig file with a camera (devices.bending.driver: camera).",
)
@click.option(
    "--out",
    type=FILE,
    default=Path("snapshot.png"),
    show_default=True,
    help="Annotated PNG to write.",
)
def snapshot_command(rig: Path, out: Path) -> None:
    """Save one annotated frame of the live camera, for setting the HSV ranges."""
    m = snapshot(rig_file(rig), out)
    for line in describe(m):
        click.echo(line, err=True)
    click.echo(str(out))


def vision_settings(rig: RigFile) -> VisionSettings:
    """The marker settings of the rig's camera entry, else the defaults (the renderer's colors)."""
    from softgrip_lab.vision.config import VisionSettings

    entry = rig.devices.bending.model_dump()
    return VisionSettings.model_validate(entry["vision"]) if "vision" in entry else VisionSettings()


def snapshot(rig: RigFile, out: Path) -> FrameMeasurement:
    """One annotated frame of the rig's live camera, written to ``out``."""
    from softgrip_lab.core.clock import RealTimeClock
    from softgrip_lab.rig.assembly import RigEnv, _make, scene_of  # the same assembly as a run
    from softgrip_lab.vision.video import opencv

    cv2 = opencv()
    from softgrip_lab.vision.overlay import draw_overlay

    if rig.devices.bending.driver != "camera":
        raise ConfigError(
            "vision snapshot: the rig's bending sensor is not a camera "
            f"(devices.bending.driver = {rig.devices.bending.driver})"
        )
    cam = _make("bending", rig.devices.bending, RigEnv(rig, RealTimeClock(), 0, scene_of(None)))
    try:
        frame, m = cam.snapshot()
    finally:
        cam.close()
    cv2.imwrite(str(out), draw_overlay(frame, m))
    return m


def describe(m: FrameMeasurement) -> list[str]:
    """One line per finger: its bending or why there is none."""
    from softgrip_lab.core.names import FINGERS

    values, reasons = m.bending(), m.reasons()
    return [
        f"{f}: {v:.2f} deg"
        if (v := values.get(f)) is not None and not math.isnan(v)
        else f"{f}: no value ({reasons.get(f)})"
        for f in FINGERS
    ]
