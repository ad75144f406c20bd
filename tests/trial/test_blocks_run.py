"""A repeat: block with a when:-skipped step and expression fields, run through the real engine
on the twin (``sglab run --no-report``): the run's events.jsonl has every cycle's steps, ids
and cycles, and the skipped step (issue 15, sections 1 and 3)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from click.testing import CliRunner

from softgrip_lab.cli import cli

PROTOCOL = """\
name: cycles
parameters: {hold_s: 2, preshape_deg: 0, slope: 40}
object: {radius_mm: 20, x_mm: 0, y_mm: 150, mount: loadcell}
steps:
  - repeat:
      times: 3
      steps:
        - {kind: ramp, id: pre, when: "${preshape_deg} > 0", finger: F1, slope_deg_s: 20,
           to_deg: '${preshape_deg}', detect_contact: false}
        - {kind: ramp, id: grasp, finger: F1, slope_deg_s: '${slope / 2}'}
        - {kind: wait_for_contact, finger: F1, timeout_s: 20, then_mu: 1}
        - {kind: wait, id: hold, duration_s: '${hold_s / 2 + cycle}'}
        - {kind: release, finger: F1}
        - {kind: wait, duration_s: 2}
measures:
  hold1_s: {signal: t_s, reduce: delta, from: {step: hold, cycle: 1},
            to: {step: hold, cycle: 1, edge: end}}
  hold2_s: {signal: t_s, reduce: delta, from: {step: hold, cycle: 2},
            to: {step: hold, cycle: 2, edge: end}}
  pre_F_N: {signal: F_N, reduce: max, from: {step: pre, cycle: 0}, to: {step: grasp, cycle: 0}}
"""


def _run(tmp_path: Path) -> Path:
    path = tmp_path / "cycles.yaml"
    path.write_text(PROTOCOL, encoding="utf-8")
    out = tmp_path / "run"
    result = CliRunner().invoke(cli, ["run", str(path), "--out", str(out), "--no-report", "-q"])
    assert result.exit_code == 0, result.output
    return out


def test_a_block_runs_every_cycle_with_ids_cycles_and_skipped_steps(tmp_path):
    out = _run(tmp_path)
    lines = (out / "trials" / "000" / "events.jsonl").read_text(encoding="utf-8").splitlines()
    events = [json.loads(line) for line in lines]
    starts = [e for e in events if e["event"] == "step_start"]
    skipped = [e for e in events if e["event"] == "step_skipped"]
    assert len(starts) == 15 and len(skipped) == 3  # 6 steps x 3 cycles, the preshape skipped
    assert [(e["id"], e["cycle"]) for e in skipped] == [("pre.0", 0), ("pre.1", 1), ("pre.2", 2)]
    assert [e["index"] for e in skipped] == [0, 6, 12]
    grasps = [(e["id"], e["cycle"], e["index"]) for e in starts if e["kind"] == "ramp"]
    assert grasps == [("grasp.0", 0, 1), ("grasp.1", 1, 7), ("grasp.2", 2, 13)]
    assert all(e["cycle"] == e["index"] // 6 for e in starts)
    contacts = [e for e in events if e["event"] == "contact"]
    assert len(contacts) == 3  # one grasp per cycle
    ends = {e["id"]: e["t_s"] for e in events if e["event"] == "step_end" and e["id"]}
    begins = {e["id"]: e["t_s"] for e in starts if e["id"]}
    holds = [round(ends[f"hold.{k}"] - begins[f"hold.{k}"], 6) for k in range(3)]
    assert holds == [1.0, 2.0, 3.0]  # ${hold_s / 2 + cycle}
    with (out / "summary.csv").open(newline="", encoding="utf-8") as fh:
        (row,) = list(csv.DictReader(fh))
    assert row["status"] == "completed"
    assert abs(float(row["hold1_s"]) - 2.0) < 0.11 and abs(float(row["hold2_s"]) - 3.0) < 0.11
    assert row["pre_F_N"] == ""  # the window's step was skipped: empty, with a warning
    (warning,) = [e for e in events if e["event"] == "measure_warning"]
    assert warning["measure"] == "pre_F_N"
    assert "'step 'pre.0' start' never happened in this trial" in warning["reason"]


def test_the_run_keeps_the_flat_protocol(tmp_path):
    out = _run(tmp_path)
    text = (out / "protocol.yaml").read_text(encoding="utf-8")
    assert "repeat" not in text
    assert text.count("kind: wait_for_contact") == 3 and "id: hold.2" in text
