"""The camera in the simulated loop: rendered frames through the real vision pipeline."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("cv2")

from softgrip_lab.protocol.loader import load_protocol
from softgrip_lab.rig.rigfile import load_rig, load_rig_text
from softgrip_lab.run.runner import run_loaded

ROOT = Path(__file__).resolve().parents[2]
LIGHT = ROOT / "protocols" / "light_touch.yaml"


def _contacts(run_dir: Path) -> dict[str, float]:
    lines = (run_dir / "trials" / "000" / "events.jsonl").read_text().splitlines()
    return {e["finger"]: e["t_s"] for e in map(json.loads, lines) if e["event"] == "contact"}


@pytest.fixture(scope="module")
def both_ways(tmp_path_factory) -> tuple:
    tmp = tmp_path_factory.mktemp("loop")
    rig, path = load_rig(ROOT / "protocols" / "rigs" / "sim.yaml")
    rendered = rig.model_copy(update={"bending_source": "rendered"})
    loaded = load_protocol(LIGHT)
    direct = run_loaded(loaded, rig, path, tmp / "direct", seed=3)
    seen = run_loaded(loaded, rendered, path, tmp / "rendered", seed=3, record_video=True)
    return direct, seen


@pytest.mark.slow
def test_rendered_and_direct_bending_reach_the_same_outcome(both_ways) -> None:
    direct, seen = both_ways
    assert direct.status == seen.status == "completed"
    a, b = _contacts(direct.dir), _contacts(seen.dir)
    assert set(a) == set(b) == {"F1", "F2"}
    for f in ("F1", "F2"):
        assert abs(a[f] - b[f]) <= 1.0  # within a few ticks of each other
    for m in ("F1_contact_force_N", "grasp_force_N"):
        assert seen.summary[m][0] < 0.1 and direct.summary[m][0] < 0.1


def test_the_recorded_video_gives_back_the_bending(both_ways, sglab, tmp_path) -> None:
    _, seen = both_ways
    video = seen.dir / "trials" / "000" / "camera.avi"
    out = tmp_path / "bending.csv"
    result = sglab(
        "vision",
        "measure",
        str(video),
        "--out",
        str(out),
        "--overlay",
        str(tmp_path / "overlay"),
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    measured = pd.read_csv(out)
    samples = pd.read_csv(seen.dir / "trials" / "000" / "samples.csv")
    assert len(measured) == len(samples)
    for f in ("F1", "F2"):
        err = measured[f"{f}_y_deg"].to_numpy() - samples[f"{f}_y_deg"].to_numpy()
        assert np.sqrt(np.mean(err**2)) < 0.5  # MJPG compression on top of the in-loop frames
    assert len(list((tmp_path / "overlay").glob("frame_*.png"))) == len(samples)


def test_snapshot_from_a_camera_rig(both_ways, sglab, tmp_path) -> None:
    _, seen = both_ways
    video = seen.dir / "trials" / "000" / "camera.avi"
    rig = tmp_path / "cam.yaml"
    rig.write_text(f"devices:\n  bending: {{driver: camera, camera: {{source: '{video}'}}}}\n")
    load_rig_text(rig.read_text(), str(rig))
    result = sglab(
        "vision", "snapshot", "--rig", str(rig), "--out", str(tmp_path / "s.png"), cwd=tmp_path
    )
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "s.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "F1: " in result.stderr and " deg" in result.stderr


def test_measure_on_a_missing_video_is_a_clear_error(sglab, tmp_path) -> None:
    result = sglab("vision", "measure", str(tmp_path / "nope.avi"), cwd=tmp_path)
    assert result.returncode == 2
    assert "cannot open as a video or image sequence" in result.stderr
    assert "Traceback" not in result.stderr
