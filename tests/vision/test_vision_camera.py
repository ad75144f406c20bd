"""The camera driver on a video file and an image sequence; errors; the rendered sim camera."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2", reason="marker tracking needs OpenCV (the [lab] extra)")

import softgrip_lab.devices.camera as camera_module
from softgrip_lab.core.errors import ConfigError, DeviceError
from softgrip_lab.core.interfaces import BendingSensor
from softgrip_lab.devices.camera import CameraBending, camera_bending, classify_source
from softgrip_lab.devices.driver_registry import drivers
from softgrip_lab.rig.assembly import build_rig
from softgrip_lab.rig.rigfile import load_rig_text
from softgrip_lab.sim.render import RenderScene, render_frame
from softgrip_lab.vision.config import CameraSettings

SCENE = RenderScene()
F1_TRUTH = [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
F2_TRUTH = 45.0
TIMEOUT_S = 10.0


def frames() -> list[np.ndarray]:
    """Rendered frames, F1 bending up frame by frame, F2 fixed."""
    rng = np.random.default_rng(0)
    return [render_frame({"F1": y, "F2": F2_TRUTH}, SCENE, rng) for y in F1_TRUTH]


@pytest.fixture(scope="module")
def video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An MJPG .avi of the rendered frames."""
    path = tmp_path_factory.mktemp("video") / "fingers.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 30.0, (640, 480))
    assert writer.isOpened()
    for f in frames():
        writer.write(f)
    writer.release()
    return path


@pytest.fixture(scope="module")
def sequence(tmp_path_factory: pytest.TempPathFactory) -> str:
    """A PNG image sequence of the rendered frames, as a frame_%04d.png pattern."""
    folder = tmp_path_factory.mktemp("seq")
    for i, f in enumerate(frames()):
        assert cv2.imwrite(str(folder / f"frame_{i:04d}.png"), f)
    return str(folder / "frame_%04d.png")


def eventually(condition: Callable[[], bool], timeout_s: float = TIMEOUT_S) -> bool:
    """Poll ``condition`` until it holds or the timeout passes."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.005)
    return condition()


def check_measurement(cam: CameraBending, tol: float) -> None:
    """The newest frame measures as one of the rendered poses."""
    _, m = cam.snapshot()
    y1, y2 = m.fingers["F1"].y_deg, m.fingers["F2"].y_deg
    assert y1 is not None and y2 is not None, m.reasons()
    assert min(abs(y1 - y) for y in F1_TRUTH) < tol and abs(y2 - F2_TRUTH) < tol


@pytest.mark.parametrize("source", ["video", "sequence"])
def test_driver_plays_a_file_to_its_end(source: str, request: pytest.FixtureRequest) -> None:
    src = str(request.getfixturevalue(source))
    cam = CameraBending(CameraSettings(source=src, fps=60.0))
    try:
        assert isinstance(cam, BendingSensor)
        assert cam.wait_frames(1, TIMEOUT_S)
        check_measurement(cam, tol=1.0 if source == "video" else 0.5)  # MJPG is lossy
        assert eventually(lambda: cam.eof)
        assert cam.frames_read == len(F1_TRUTH)
        assert cam.last_error == f"{classify_source(src).label}: end of input after 6 frames"
        assert cam.read_bending() == {"F1": None, "F2": None}
        assert cam.missing_reason == cam.last_error
    finally:
        cam.close()


def test_fresh_frames_give_values_and_old_ones_are_stale(sequence: str) -> None:
    # two frames a second, stale after 0.2 s: each frame is fresh, then stale, then replaced
    cam = CameraBending(CameraSettings(source=sequence, fps=2.0, max_age_s=0.2))
    try:
        assert cam.wait_frames(1, TIMEOUT_S)
        got: dict[str, float | None] = {}
        assert eventually(lambda: got.update(cam.read_bending()) or got["F2"] is not None)
        assert got["F2"] == pytest.approx(F2_TRUTH, abs=0.5)
        assert eventually(
            lambda: (
                cam.read_bending() == {"F1": None, "F2": None}
                and (cam.missing_reason or "").startswith("stale: newest frame is")
            )
        )
        assert not cam.eof
    finally:
        cam.close()


def test_file_playback_is_paced_at_the_configured_rate(sequence: str) -> None:
    t0 = time.monotonic()
    cam = CameraBending(CameraSettings(source=sequence, fps=20.0))
    try:
        assert eventually(lambda: cam.eof)
        assert time.monotonic() - t0 >= (len(F1_TRUTH) - 1) / 20.0
    finally:
        cam.close()


def test_one_measurement_per_frame(sequence: str, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    real = camera_module.measure_frame
    monkeypatch.setattr(
        camera_module,
        "measure_frame",
        lambda frame, settings: calls.append(1) or real(frame, settings),
    )
    cam = CameraBending(CameraSettings(source=sequence, realtime=False))
    try:
        assert eventually(lambda: cam.eof)
        for _ in range(3):
            cam.snapshot()
            cam.read_bending()
        assert len(calls) == 1
    finally:
        cam.close()


def test_close_stops_the_thread_and_is_idempotent(sequence: str) -> None:
    cam = CameraBending(CameraSettings(source=sequence, fps=1.0))
    assert cam.wait_frames(1, TIMEOUT_S)
    cam.close()
    cam.close()
    assert not cam._grabber._thread.is_alive()
    assert cam.read_bending() == {"F1": None, "F2": None}


@pytest.mark.parametrize(
    ("source", "message"),
    [
        (99, "camera 99: no such device or it is busy"),
        ("/dev/video99", "camera /dev/video99: no such device or it is busy"),
        ("{tmp}/missing.avi", "video file {tmp}/missing.avi: cannot open (no such file)"),
        (
            "{tmp}/garbage.avi",
            ("video file {tmp}/garbage.avi: cannot open (not a video OpenCV can decode)"),
        ),
        (
            "{tmp}/none_%04d.png",
            (
                "image sequence {tmp}/none_%04d.png: cannot open (no readable "
                "image matches the pattern)"
            ),
        ),
    ],
)
def test_unopenable_sources_raise_a_clear_device_error(
    source: int | str, message: str, tmp_path: Path
) -> None:
    (tmp_path / "garbage.avi").write_text("not a video")
    if isinstance(source, str):
        source = source.format(tmp=tmp_path)
    with pytest.raises(DeviceError) as info:
        CameraBending(CameraSettings(source=source))
    assert str(info.value) == message.format(tmp=tmp_path)


def test_the_camera_driver_is_registered_and_validates_its_spec(sequence: str) -> None:
    assert drivers()[("bending", "camera")] is camera_bending
    cam = camera_bending(
        {
            "driver": "camera",
            "camera": {"source": sequence, "fps": 100},
            "vision": {"min_area_px": 50},
        },
        None,
    )
    try:
        assert cam.vision.min_area_px == 50 and cam.camera.fps == 100
    finally:
        cam.close()
    with pytest.raises(
        ConfigError,
        match=r"devices\.bending\.camera\.fps: Input should be "
        "greater than 0",
    ):
        camera_bending({"driver": "camera", "camera": {"source": 0, "fps": 0}}, None)
    with pytest.raises(ConfigError, match=r"devices\.bending\.camara: Extra inputs"):
        camera_bending({"driver": "camera", "camara": {"source": 0}}, None)


def test_the_rendered_sim_camera_measures_the_twins_fingers() -> None:
    rig = load_rig_text("name: cam\ndevices:\n  bending: {driver: sim_camera}\n", "cam.yaml")
    built = build_rig(rig, None, seed=3)
    try:
        built.valves.set_duty({"F1": 45.0, "F2": 35.0})
        built.clock.sleep_until(3.0)
        reading = built.bending.read_bending()
        truth = built.world.truth()
        for name in ("F1", "F2"):
            want = truth.fingers[name].y_seen_deg
            assert want > 10.0
            assert reading[name] == pytest.approx(want, abs=0.5)
        assert built.bending.read_bending() == reading  # one frame per sample
    finally:
        built.close()


def test_a_rig_file_selects_the_camera_with_its_settings(sequence: str) -> None:
    text = (
        f"name: cam\ndevices:\n  bending:\n    driver: camera\n"
        f"    camera: {{source: '{sequence}', fps: 50, max_age_s: 0.5}}\n"
        "    vision: {min_circularity: 0.6}\n"
    )
    built = build_rig(load_rig_text(text, "cam.yaml"), None, seed=0)
    try:
        assert isinstance(built.bending, CameraBending)
        assert built.bending.camera.max_age_s == 0.5
        assert built.bending.vision.min_circularity == 0.6
    finally:
        built.close()
    missing = text.replace(sequence, "/nonexistent/frame_%04d.png")
    with pytest.raises(DeviceError, match="image sequence /nonexistent/frame_%04d.png: cannot"):
        build_rig(load_rig_text(missing, "cam.yaml"), None, seed=0)


def test_vision_measure_without_opencv_gives_the_install_hint(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    from click.testing import CliRunner

    from softgrip_lab.cli import cli

    monkeypatch.setitem(sys.modules, "cv2", None)  # ``import cv2`` now raises ImportError
    for name in [
        m
        for m in sys.modules
        if m == "softgrip_lab.vision.video"
        or m.startswith(
            (
                "softgrip_lab.vision.markers",
                "softgrip_lab.vision.overlay",
                "softgrip_lab.vision.bending",
            )
        )
    ]:
        monkeypatch.delitem(sys.modules, name)
    video = tmp_path / "fingers.avi"
    video.write_bytes(b"")
    result = CliRunner().invoke(cli, ["vision", "measure", str(video)])
    assert isinstance(result.exception, SystemExit), result.exception
    assert result.exit_code == 2
    assert "OpenCV" in result.stderr and "pip install 'softgrip-lab[lab]'" in result.stderr
    assert "Traceback" not in result.output and "ModuleNotFoundError" not in result.output
    assert not (tmp_path / "fingers.csv").exists()
