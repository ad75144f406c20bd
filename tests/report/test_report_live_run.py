"""``sglab report`` on a live run (manifest ``running``) through the command line: the run's own
records (summary.csv, the manifest, every trial's files) are not touched, so the runner's later
rows still go to the file ``--resume`` reads (issue 13, section 4)."""

from __future__ import annotations

import json
import time
from pathlib import Path

from click.testing import CliRunner

from softgrip_lab.cli import cli
from softgrip_lab.engine.rigfile import RigFile
from softgrip_lab.engine.runner import run_loaded
from softgrip_lab.protocol.loader import load_protocol_text

SWEEP = """\
name: live
parameters: {mu: 0}
sweep: {grid: {mu: [0, 3]}}
object: {radius_mm: 20, x_mm: 0, y_mm: 150}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 20}
  - {kind: wait_for_contact, finger: F1, timeout_s: 20, then_mu: "${mu}"}
  - {kind: wait, id: hold, duration_s: 1}
measures:
  grip_N: {signal: F_N, reduce: mean, from: {step: hold}}
"""
RECORDS = ("summary.csv", "manifest.json", "protocol.yaml", "trials")


def _records(run: Path) -> dict[str, tuple[int, int, bytes]]:
    files = [p for name in RECORDS for p in [run / name, *(run / name).rglob("*")] if p.is_file()]
    return {str(p.relative_to(run)): (p.stat().st_ino, p.stat().st_mtime_ns, p.read_bytes())
            for p in files}


def test_report_on_a_live_run_leaves_its_records_alone(tmp_path: Path) -> None:
    run = tmp_path / "run"
    run_loaded(load_protocol_text(SWEEP, "live.yaml"), RigFile(), "<built-in sim>", run)
    manifest = json.loads((run / "manifest.json").read_text())
    manifest["status"] = "running"  # trial 1 still going: its row is not written yet
    (run / "manifest.json").write_text(json.dumps(manifest))
    lines = (run / "summary.csv").read_text().splitlines(keepends=True)
    (run / "summary.csv").write_text("".join(lines[:2]))
    before = _records(run)
    time.sleep(0.01)  # a rewrite would show in the mtime even on a coarse clock
    result = CliRunner().invoke(cli, ["report", str(run)])
    assert result.exit_code == 0, result.output
    assert _records(run) == before
    assert "has not ended" in result.output and "Traceback" not in result.output
