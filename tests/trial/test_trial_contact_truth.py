"""The tick loop writes the twin's truth about contact only when the rig has a simulated world."""

from __future__ import annotations

from softgrip_lab.core.columns import SAMPLE_COLUMNS
from softgrip_lab.data.memory import MemoryTrialWriter
from softgrip_lab.protocol.loader import TrialPoint, load_protocol_text
from softgrip_lab.rig.assembly import build_rig
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.trial.loop import run_trial
from softgrip_lab.trial.spec import derive_spec

GRASP = """\
name: truth
object: {radius_mm: 20, x_mm: 0, y_mm: 150, mount: loadcell}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 4}
  - {kind: wait_for_contact, finger: F1, timeout_s: 30}
  - {kind: release, finger: F1}
  - {kind: wait, duration_s: 2}
"""
TRUTH = {"true_contact", "true_release", "detection_truth"}


def _events(keep_world: bool) -> list[dict]:
    protocol = load_protocol_text(GRASP, "truth.yaml").resolve({})
    rig = build_rig(RigFile(), protocol.object, 3)
    if not keep_world:
        rig.world = None  # what the loop sees on a real rig: no twin behind the devices
    writer = MemoryTrialWriter(SAMPLE_COLUMNS)
    outcome = run_trial(rig, derive_spec(RigFile(), protocol, TrialPoint(0, 0, 0, {}), 3), writer)
    assert outcome.status == "completed", outcome.reason
    return writer.events


def test_the_twin_writes_the_touch_its_release_and_the_truth_at_detection() -> None:
    events = [e for e in _events(True) if e["event"] in TRUTH | {"contact"}]
    kinds = [(e["event"], e["finger"]) for e in events]
    assert kinds == [
        ("true_contact", "F1"),
        ("detection_truth", "F1"),
        ("contact", "F1"),
        ("true_release", "F1"),  # vented: the finger leaves the cylinder
    ]
    touch, truth, contact, release = events
    assert touch["armed"] is True and touch["y_touch_deg"] < touch["y_free_deg"]
    assert truth["t_s"] == contact["t_s"] > touch["t_s"]
    assert truth["in_contact"] is True and truth["normal_N"] > 0
    assert release["t_s"] > contact["t_s"]


def test_without_a_world_the_loop_writes_no_truth() -> None:
    events = _events(False)
    assert any(e["event"] == "contact" for e in events)
    assert not any(e["event"] in TRUTH for e in events)
