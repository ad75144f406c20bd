"""`sglab devices check`: every device opened, read once, vented; failures named."""

from __future__ import annotations

import pytest

from softgrip_lab.engine.devcheck import check_devices
from softgrip_lab.engine.rigfile import load_rig_text


def test_the_simulated_rig_checks_out() -> None:
    checks = check_devices(load_rig_text("name: sim\n", "sim.yaml"))
    assert [c.role for c in checks] == ["bending", "loadcell", "arm", "valves"]  # valves last
    assert all(c.ok for c in checks)
    assert checks[-1].detail == "vented" and checks[0].detail.startswith("F1 ")


def test_unknown_and_unavailable_drivers_are_reported_not_raised() -> None:
    rig = load_rig_text("devices:\n  valves: {driver: boardd}\n  arm: {driver: franky}\n", "r.yaml")
    by_role = {c.role: c for c in check_devices(rig)}
    assert not by_role["valves"].ok and "unknown driver 'boardd'" in by_role["valves"].detail
    assert not by_role["arm"].ok and "missing 'host'" in by_role["arm"].detail
    assert by_role["bending"].ok


def test_cli_exit_code_and_table(tmp_path, run_sglab, repo) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("devices:\n  arm: {driver: franky, host: 127.0.0.1}\n")
    result = run_sglab("devices", "check", "--rig", str(bad), cwd=tmp_path)
    assert result.returncode == 1
    assert "FAILED" in result.stdout and "softgrip-lab[franka]" in result.stdout
    ok = run_sglab("devices", "check", "--rig", str(repo / "protocols" / "rigs" / "sim.yaml"), cwd=tmp_path)
    assert ok.returncode == 0 and ok.stdout.count(" ok ") == 4


# -- the camera: "ok" only after a frame was seen ---------------------------------------------


def _camera_rig(source: str, max_age_s: float) -> str:
    return ("name: cam\ndevices:\n  bending:\n    driver: camera\n"
            f"    camera: {{source: '{source}', max_age_s: {max_age_s}}}\n")


def _bending_check(rig_text: str):
    return next(c for c in check_devices(load_rig_text(rig_text, "cam.yaml"))
                if c.role == "bending")


def _write_avi(path, frames) -> None:
    import cv2

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 30.0, (640, 480))
    assert writer.isOpened()
    for frame in frames:
        writer.write(frame)
    writer.release()


def test_a_camera_that_opens_but_sends_no_frame_fails(tmp_path) -> None:
    pytest.importorskip("cv2")
    empty = tmp_path / "empty.avi"  # a valid MJPG file with no frame: OpenCV opens it
    _write_avi(empty, [])
    check = _bending_check(_camera_rig(str(empty), 0.2))
    assert not check.ok, check
    assert "0 frames" in check.detail and str(empty) in check.detail


def test_a_camera_whose_reads_stall_fails_after_max_age_plus_the_open_time(monkeypatch) -> None:
    pytest.importorskip("cv2")
    import softgrip_lab.devices.camera as camera
    from softgrip_lab.testing.camera import StalledCapture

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
    pytest.importorskip("cv2")
    import numpy as np

    from softgrip_lab.vision.render import RenderScene, render_frame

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
