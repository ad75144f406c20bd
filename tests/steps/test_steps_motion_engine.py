"""``move_to`` and ``wait_until`` through the real engine on the twin, seen in the written data."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from softgrip_lab.testing.protocols import grasp_protocol

TS = 0.1  # the default twin's tick (s)


def _trial(run, i: int = 0) -> tuple[pd.DataFrame, list[dict]]:
    d = run.dir / "trials" / f"{i:03d}"
    events = [json.loads(line) for line in (d / "events.jsonl").read_text().splitlines()]
    return pd.read_csv(d / "samples.csv"), events


def _edges(events: list[dict], step_id: str) -> tuple[float, float]:
    """(start, end) trial times of the step with this id."""
    start = next(e for e in events if e["event"] == "step_start" and e["id"] == step_id)
    end = next(e for e in events if e["event"] == "step_end" and e["id"] == step_id)
    return start["t_s"], end["t_s"]


UP_AND_DOWN = """
name: up_and_down
steps:
  - {kind: move_to, id: up, finger: both, bending_deg: 30, slope_deg_s: 5, timeout_s: 20}
  - {kind: wait, duration_s: 3}
  - {kind: move_to, id: down, finger: F1, bending_deg: 10, slope_deg_s: 4, timeout_s: 20}
  - {kind: wait, duration_s: 8}
"""


def test_move_to_goes_up_then_down_and_ends_once_the_bending_is_within_tolerance(
    run_text, exact_rig
) -> None:
    run = run_text(UP_AND_DOWN, exact_rig)
    assert run.status == "completed", run.manifest["reason"]
    s, ev = _trial(run)
    at = s.set_index("t_s")
    t0, t1 = _edges(ev, "up")
    rising = s[(s["t_s"] > t0) & (s["t_s"] <= t1)]
    np.testing.assert_allclose(rising["F1_ref_deg"], np.minimum(5 * rising["t_s"], 30))
    for f in ("F1", "F2"):  # both within 1 deg when it ended, not both one tick before
        assert abs(at.loc[t1, f"{f}_y_deg"] - 30) <= 1
    before = at.loc[round(t1 - TS, 9)]
    assert max(abs(before["F1_y_deg"] - 30), abs(before["F2_y_deg"] - 30)) > 1
    d0, d1 = _edges(ev, "down")
    falling = s[(s["t_s"] > d0) & (s["t_s"] <= d1)]
    start = at.loc[d0, "F1_ref_deg"]  # the live reference the ramp falls from
    np.testing.assert_allclose(
        falling["F1_ref_deg"], np.maximum(start - 4 * (falling["t_s"] - d0), 10)
    )
    assert abs(at.loc[d1, "F1_y_deg"] - 10) <= 1 < abs(at.loc[round(d1 - TS, 9), "F1_y_deg"] - 10)
    assert s["F1_ref_deg"].iloc[-1] == 10 and s["F2_ref_deg"].iloc[-1] == 30
    assert abs(s["F1_y_deg"].iloc[-1] - 10) < 0.5  # the tracking loop settles there
    assert not [e for e in ev if e["event"] == "contact"]  # move_to never detects contact


def test_move_to_fails_the_trial_at_its_timeout_with_where_the_finger_got(
    run_text, exact_rig
) -> None:
    text = (
        "name: too_slow\nsteps:\n"
        "  - {kind: move_to, finger: F2, bending_deg: 60, slope_deg_s: 5, timeout_s: 3}\n"
        "  - {kind: wait, duration_s: 1}\n"
    )
    run = run_text(text, exact_rig)
    assert run.status == "failed"
    s, ev = _trial(run)
    end = ev[-1]
    assert end["event"] == "trial_end" and end["status"] == "failed"
    assert end["t_s"] == pytest.approx(3.0)
    y = s.set_index("t_s").loc[end["t_s"], "F2_y_deg"]
    assert end["reason"] == (
        f"move_to: F2 at {y:.2f} deg, not within tolerance_deg = 1 deg of "
        "bending_deg = 60 deg within timeout_s = 3 s"
    )
    assert run.summary["status"].tolist() == ["failed"]
    assert "move_to: F2 at" in run.summary["reason"].iloc[0]


def test_wait_until_ends_once_the_force_has_held_above_the_value_for_s(run_text, exact_rig) -> None:
    text = grasp_protocol(
        "grip",
        slope_deg_s=4,
        timeout_s=30,
        then=[
            "{kind: wait_until, id: grip, signal: F_N, above: 0.08, for_s: 0.5, timeout_s: 10}",
            "{kind: release, finger: F1}",
            "{kind: wait_until, id: vented, signal: F1_y_deg, below: 5, timeout_s: 10}",
        ],
    )
    run = run_text(text, exact_rig)
    assert run.status == "completed", run.manifest["reason"]
    s, ev = _trial(run)
    t0, t1 = _edges(ev, "grip")
    window = s[(s["t_s"] > t0 - 1e-9) & (s["t_s"] <= t1 + 1e-9)]
    held = window[window["t_s"] >= t1 - 0.5 - 1e-9]
    assert len(held) == 6 and (held["F_N"] > 0.08).all()  # 0.5 s of ticks, both ends in
    at = s.set_index("t_s")
    assert at.loc[round(t1 - 0.5 - TS, 9), "F_N"] <= 0.08  # the hold began 0.5 s before the end
    assert len(window) > len(held)  # the force took a while to build up after the contact
    _, v1 = _edges(ev, "vented")
    assert at.loc[v1, "F1_y_deg"] < 5 <= at.loc[round(v1 - TS, 9), "F1_y_deg"]


def test_wait_until_fails_the_trial_at_its_timeout_with_the_condition(run_text, exact_rig) -> None:
    text = grasp_protocol(
        "weak",
        slope_deg_s=4,
        timeout_s=30,
        then=["{kind: wait_until, signal: F_N, above: 3, for_s: 1, timeout_s: 4}"],
    )
    run = run_text(text, exact_rig)
    s, ev = _trial(run)
    start = next(e for e in ev if e["event"] == "step_start" and e["kind"] == "wait_until")
    end = ev[-1]
    assert end["status"] == "failed"
    assert end["t_s"] == pytest.approx(start["t_s"] + 4)
    last = s.set_index("t_s").loc[end["t_s"], "F_N"]
    assert end["reason"] == (
        "wait_until: F_N > 3 N did not hold for for_s = 1 s within timeout_s = 4 s "
        f"(last value: {last:g} N)"
    )
