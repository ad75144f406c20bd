"""`sglab devices check` on a camera: "ok" only after a frame was seen, waited for up to
``max_age_s`` plus the open time; a camera that opens but sends nothing fails."""

from __future__ import annotations

import pytest

from softgrip_lab.rig.devcheck import check_devices
from softgrip_lab.rig.rigfile import load_rig_text

cv2 = pytest.importorskip("cv2", reason="the camera driver needs OpenCV (the [lab] extra)")


def _camera_rig(source: str, max_age_s: float) -> str:
    return (
        "name: cam\ndevices:\n  bending:\n    driver: camera\n"
        f"    camera: {{source: '{source}', max_age_s: {max_age_s}}}\n"
    )


def _bending_check(rig_text: str):
    return next(
        c for c in check_devices(load_rig_text(rig_text, "cam.yaml")) if c.role == "bending"
    )


def _write_avi(path, frames) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 30.0, (640, 480))
    assert writer.isOpened()
    for frame in frames:
        writer.write(frame)
    writer.release()


def test_a_camera_that_opens_but_sends_no_frame_fails(tmp_path) -> None:
    empty = tmp_path / "empty.avi"  # a valid MJPG file with no frame: OpenCV opens it
    _write_avi(empty, [])
    check = _bending_check(_camera_rig(str(empty), 0.2))
    assert not check.ok, check
    assert "0 frames" in check.detail and str(empty) in check.detail


def test_a_camera_whose_reads_stall_fails_after_max_age_plus_the_open_time(monkeypatch) -> None:
    import softgrip_lab.devices.camera as camera
    from softgrip_lab.testing.capture_standins import StalledCapture

    stalled = StalledCapture(stall_s=1.0)
    source = camera.Source("device", 7, "camera 7")
    monkeypatch.setattr(camera, "open_capture", lambda settings: (stalled, source))
    check = _bending_check(_camera_rig("7", 0.05))
    assert not check.ok, check
    assert stalled.reads >= 1
    # either the wait ran out or (on a very slow machine) the stalled read failed first
    assert "no frame within" in check.detail or "after 0 frames" in check.detail, check.detail
    assert "camera 7" in check.detail


def test_a_working_camera_reports_the_bending_of_its_first_frame(tmp_path) -> None:
    import numpy as np

    from softgrip_lab.sim.render import RenderScene, render_frame

    truth = {"F1": 30.0, "F2": 45.0}
    frame = render_frame(truth, RenderScene(), np.random.default_rng(0))
    video = tmp_path / "fingers.avi"
    _write_avi(video, [frame] * 60)
    # a generous max_age_s: the first frame must not be missed on a busy machine
    check = _bending_check(_camera_rig(str(video), 10.0))
    assert check.ok, check
    values = dict(part.split(" ", 1) for part in check.detail.split(", "))
    for finger, y in truth.items():
        assert values[finger].endswith(" deg"), check.detail
        assert abs(float(values[finger].removesuffix(" deg")) - y) < 2.0, check.detail
