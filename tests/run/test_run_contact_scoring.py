"""The researcher's four findings on the paper's detector, reproduced on the twin and scored.

Each case is a small protocol run on the default simulated rig (seed 0); the detection scoring
(summary columns, from the twin's ``true_contact`` events) must say what the researcher saw:
missed, false, or detected with its latency.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

import softgrip_lab
from softgrip_lab.data.contact_score import detection_columns
from softgrip_lab.protocol.loader import load_protocol
from softgrip_lab.run.runner import columns_of

PINCH = "object: {radius_mm: 20, x_mm: 0, y_mm: 150, mount: loadcell}\n"
POWER = "object: {radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: loadcell}\n"
MEASURE = "measures:\n  F_end_N: {signal: F_N, reduce: last}\n"


def _ramp_protocol(name: str, head: str, slope: str, obj: str = PINCH, pre: str = "") -> str:
    return (
        f"name: {name}\ndescription: F1 ramps onto the cylinder.\n{head}{obj}steps:\n{pre}"
        f"  - {{kind: ramp, finger: F1, slope_deg_s: {slope}}}\n"
        "  - {kind: wait_for_contact, finger: F1, timeout_s: 120}\n" + MEASURE
    )


def _run(tmp_path: Path, text: str) -> tuple[pd.DataFrame, list[list[dict]]]:
    """Run a protocol on the twin (seed 0): its summary and each trial's contact events."""
    path = tmp_path / "p.yaml"
    path.write_text(text, encoding="utf-8")
    run = softgrip_lab.run_protocol(path, out=tmp_path / "run", seed=0)
    assert set(run.summary["status"]) == {"completed"}  # the trials look fine...
    data = softgrip_lab.load_run(run.dir)
    contacts = [
        [e for e in data.events(i) if e.get("event") == "contact" and e["finger"] == "F1"]
        for i in range(len(run.summary))
    ]
    return run.summary, contacts


def test_a_ramp_of_1_deg_s_misses_the_touch_until_the_duty_saturates(tmp_path: Path) -> None:
    summary, contacts = _run(tmp_path, _ramp_protocol("slow", "", "1"))
    s = summary.iloc[0]
    assert s["F1_missed"] == 1 and s["F1_false_contacts"] == 0  # ...but the scoring says missed
    (c,) = contacts[0]
    assert c["d_con_pct"] == pytest.approx(100.0)
    assert c["y_con_deg"] == pytest.approx(85.7, abs=2.0)  # researcher: 85.7 deg
    assert float(s["F1_detect_force_N"]) == pytest.approx(0.72, abs=0.1)  # and 0.72 N
    assert float(s["F1_detect_latency_s"]) > 30.0  # a minute after the touch


def test_ramps_of_8_deg_s_and_faster_fire_in_free_air(tmp_path: Path) -> None:
    head = "parameters: {slope: 8}\nsweep:\n  grid:\n    slope: [8, 12, 20]\n"
    summary, contacts = _run(tmp_path, _ramp_protocol("fast", head, '"${slope}"'))
    assert list(summary["F1_false_contacts"]) == [1, 1, 1]
    assert list(summary["F1_missed"]) == [0, 0, 0]
    assert summary["F1_detect_latency_s"].isna().all()  # a false detection has no latency
    assert list(summary["F1_detect_force_N"]) == [0.0, 0.0, 0.0]
    bending = [c["y_con_deg"] for (c,) in contacts]
    # researcher: 8 to 11 deg; seed 0 here 10.4, 8.6, 7.0 deg (the twin's valves at 20.5 % dead
    # zone); the touch is at 27 deg, so each fired in free air
    assert all(6.5 <= y <= 12.0 for y in bending), bending


def test_from_a_held_pre_shape_of_65_deg_it_detects_at_99_deg(tmp_path: Path) -> None:
    pre = (
        "  - {kind: ramp, finger: F1, slope_deg_s: 4, to_deg: 65, detect_contact: false}\n"
        "  - {kind: wait, duration_s: 20}\n"
    )
    summary, contacts = _run(tmp_path, _ramp_protocol("pre", "", "1", POWER, pre))
    s = summary.iloc[0]
    (c,) = contacts[0]
    assert c["y_con_deg"] == pytest.approx(99.0, abs=2.0)  # touched at 72 deg
    assert s["F1_missed"] == 1 and s["F1_false_contacts"] == 0
    assert float(s["F1_detect_latency_s"]) > 20.0
    assert float(s["F1_detect_force_N"]) > 0.3


def test_with_e_tr_of_7_or_more_it_never_fires_before_full_duty(tmp_path: Path) -> None:
    head = (
        "parameters: {e_tr: 7}\nsweep:\n  grid:\n    e_tr: [3.88, 7, 9]\n"
        'fingers:\n  F1: {e_tr_deg: "${e_tr}"}\n'
    )
    summary, contacts = _run(tmp_path, _ramp_protocol("etr", head, "4"))
    assert list(summary["F1_missed"]) == [0, 1, 1]  # the paper's 3.88 deg detects in time
    assert list(summary["F1_false_contacts"]) == [0, 0, 0]
    assert float(summary["F1_detect_latency_s"].iloc[0]) < 2.0
    for (c,) in contacts[1:]:
        assert c["d_con_pct"] == pytest.approx(100.0), c


def test_the_columns_are_a_simulated_rigs_only() -> None:
    loaded = load_protocol(Path(__file__).parents[2] / "protocols" / "single_finger_sweep.yaml")
    assert set(detection_columns()) <= set(columns_of(loaded, simulated=True))
    assert not set(detection_columns()) & set(columns_of(loaded, simulated=False))


def test_plan_prints_the_scoring_and_warns_on_false_and_missed_contacts(tmp_path: Path) -> None:
    from rich.console import Console

    from softgrip_lab.cli.plan import print_plan
    from softgrip_lab.rig.rigfile import RigFile
    from softgrip_lab.run.rehearsal import plan_protocol

    head = "parameters: {slope: 4}\nsweep:\n  grid:\n    slope: [1, 4, 8]\n"
    path = tmp_path / "p.yaml"
    path.write_text(_ramp_protocol("plan", head, '"${slope}"'), encoding="utf-8")
    plan = plan_protocol(load_protocol(path), RigFile(), seed=0)
    slow, good, fast = plan.points
    assert (
        slow.detection_columns["F1_missed"] == 1
        and fast.detection_columns["F1_false_contacts"] == 1
    )
    assert good.detection_warnings == [] and plan.detection_problems == [slow, fast]
    console = Console(record=True, width=200)
    print_plan(plan, console)
    text = console.export_text()
    assert text.count("contact detection against the twin's truth: F1_detect_latency_s") == 3
    assert "F1: missed contact: touched at 26.9 s, the detector fired only once the duty" in text
    assert "F1: false contact at 2.2 s: the detector fired at 10.3 deg" in text
    assert "false or missed a contact in 2 of 3 rehearsed trials" in text


@pytest.mark.parametrize(
    "name", ["light_touch", "single_finger_sweep", "asymmetric_grasp", "pullout_sweep"]
)
def test_the_shipped_grasps_detect_every_touch_in_time(name: str) -> None:
    """At the paper's 4 deg/s the detector finds each touch within 2 s, never falsely (seeds
    0-4 give 0.8 to 1.8 s and 0.010 to 0.036 N; this checks seed 0's rehearsal)."""
    from softgrip_lab.rig.rigfile import load_rig
    from softgrip_lab.run.rehearsal import plan_protocol

    path = Path(__file__).parents[2] / "protocols" / f"{name}.yaml"
    rig, rig_path = load_rig(None, path)
    plan = plan_protocol(load_protocol(path), rig, 0, rig_path)
    assert plan.detection_problems == []
    for p in plan.points:
        for f, score in p.detection.items():
            if score.detections:
                (d,) = score.detections
                assert 0.0 < d.latency_s < 2.0 and 0.0 < d.detection.force_N < 0.05, (f, d)
