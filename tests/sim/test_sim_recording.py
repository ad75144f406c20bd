"""--record-video is an observer: the twin's data are the same with and without the video."""

from __future__ import annotations

import pytest

pytest.importorskip("cv2")

import cv2

from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.runner import run_loaded

PROTOCOL = """
name: filmed
object: {radius_mm: 20, x_mm: 0, y_mm: 150}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 20}
  - {kind: wait_for_contact, finger: F1, timeout_s: 20, then_mu: 3}
  - {kind: ramp, finger: F2, slope_deg_s: 20}
  - {kind: wait_for_contact, finger: F2, timeout_s: 20, then_mu: 3}
  - {kind: wait, id: hold, duration_s: 1}
measures:
  grip_N: {signal: F_N, reduce: max, from: {step: hold}}
"""


def test_recording_a_video_does_not_change_the_data(tmp_path) -> None:
    loaded = load_protocol_text(PROTOCOL)
    plain = run_loaded(loaded, RigFile(), "<built-in sim>", tmp_path / "plain", seed=5)
    filmed = run_loaded(
        loaded, RigFile(), "<built-in sim>", tmp_path / "filmed", seed=5, record_video=True
    )
    a, b = plain.dir / "trials" / "000", filmed.dir / "trials" / "000"
    for name in ("samples.csv", "forces.csv", "events.jsonl"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert (plain.dir / "summary.csv").read_bytes() == (filmed.dir / "summary.csv").read_bytes()
    assert not (a / "camera.avi").exists()
    video = cv2.VideoCapture(str(b / "camera.avi"))
    frames = int(video.get(cv2.CAP_PROP_FRAME_COUNT))
    video.release()
    ticks = (a / "samples.csv").read_text().count("\n") - 1
    assert frames == ticks
