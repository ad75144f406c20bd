"""examples/protocols/regrasp_cycles.yaml (repeat:, when:, ${...} expressions) validates and
runs on the twin as its comments say."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from click.testing import CliRunner

from softgrip_lab.cli import cli

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "protocols" / "regrasp_cycles.yaml"


def _events(run: Path, trial: int) -> list[dict]:
    text = (run / "trials" / f"{trial:03d}" / "events.jsonl").read_text(encoding="utf-8")
    return [json.loads(line) for line in text.splitlines()]


def test_the_regrasp_example_runs_three_cycles_with_and_without_a_preshape(tmp_path):
    out = tmp_path / "run"
    args = ["run", str(EXAMPLE), "--out", str(out), "--no-report", "-q"]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0, result.output
    with (out / "summary.csv").open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["preshape_deg"], r["status"]) for r in rows] == [
        ("0", "completed"),
        ("10", "completed"),
    ]
    for row in rows:  # a held grasp pushes on the load cell; an open hand barely does
        assert float(row["first_grasp_force_N"]) > 0.02 and float(row["last_grasp_force_N"]) > 0.02
        assert float(row["open_force_N"]) < float(row["last_grasp_force_N"])
    for trial, skipped in ((0, 6), (1, 0)):  # preshape_deg = 0 skips the 2 preshape steps x 3
        events = _events(out, trial)
        assert sum(e["event"] == "step_skipped" for e in events) == skipped
        assert sum(e["event"] == "step_start" for e in events) == 22 - skipped
        contacts = [e for e in events if e["event"] == "contact"]
        assert len(contacts) == 6  # both fingers, every cycle
    grasps = [e for e in _events(out, 0) if e["event"] == "step_start" and e["id"] == "grasp.2"]
    assert [e["cycle"] for e in grasps] == [2]


def test_the_regrasp_example_validates():
    result = CliRunner().invoke(cli, ["validate", str(EXAMPLE)])
    assert result.exit_code == 0, result.output
