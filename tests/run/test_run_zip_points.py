"""A zip x points sweep runs end to end on the twin: one trial per combined point, in order
(grid, then zip, then points), each with its own values in summary.csv and events.jsonl."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from click.testing import CliRunner

from softgrip_lab import api
from softgrip_lab.cli import cli
from softgrip_lab.testing.protocols import PINCH, grasp_protocol

PROTOCOL = grasp_protocol(
    "zip_points_run",
    slope_deg_s=20,
    then_mu='"${mu}"',
    obj=PINCH,
    head=[
        "parameters: {mu: 1, hold_s: 0.5, e_des: 1, tag: a}",
        "sweep:",
        "  zip: {mu: [0, 2], hold_s: [0.3, 0.6]}",
        "  points:",
        "    - {e_des: 1, tag: a}",
        "    - {e_des: 3, tag: b}",
    ],
    then=[
        '{kind: hold, id: hold, finger: F1, mu: "${e_des}", duration_s: "${hold_s}"}',
        "{kind: prompt, message: 'tag ${tag}'}",
    ],
    measures=[
        "hold_end_s: {signal: t_s, reduce: last, from: {step: hold}, to: {step: hold, edge: end}}",
        "hold_start_s: {signal: t_s, reduce: first, from: {step: hold}}",
    ],
)

EXPECTED = [
    {"mu": "0", "hold_s": "0.3", "e_des": "1", "tag": "a"},
    {"mu": "0", "hold_s": "0.3", "e_des": "3", "tag": "b"},
    {"mu": "2", "hold_s": "0.6", "e_des": "1", "tag": "a"},
    {"mu": "2", "hold_s": "0.6", "e_des": "3", "tag": "b"},
]


def _summary(run_dir: Path) -> list[dict[str, str]]:
    with (run_dir / "summary.csv").open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_a_zip_x_points_protocol_runs_every_combined_point_in_order(tmp_path: Path) -> None:
    path = tmp_path / "zp.yaml"
    path.write_text(PROTOCOL, encoding="utf-8")
    run = api.run_protocol(path, out=tmp_path / "run", seed=1)
    rows = _summary(run.dir)
    assert list(rows[0])[:6] == ["trial", "repeat", "mu", "hold_s", "e_des", "tag"]
    assert [{k: r[k] for k in EXPECTED[0]} for r in rows] == EXPECTED
    assert [r["status"] for r in rows] == ["completed"] * 4
    # each trial ran with its own point: its hold lasted its zipped hold_s
    held = [float(r["hold_end_s"]) - float(r["hold_start_s"]) for r in rows]
    assert [round(h, 1) for h in held] == [0.3, 0.3, 0.6, 0.6]
    for i, expected in enumerate(EXPECTED):
        events = (run.dir / "trials" / f"{i:03d}" / "events.jsonl").read_text(encoding="utf-8")
        start = json.loads(events.splitlines()[0])
        assert {k: str(v) for k, v in start["values"].items()} == expected
        prompts = [e for e in map(json.loads, events.splitlines()) if e["event"] == "prompt"]
        assert [e["message"] for e in prompts] == [f"tag {expected['tag']}"]
    manifest = json.loads((run.dir / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["swept"] == ["mu", "hold_s", "e_des", "tag"] and manifest["n_trials"] == 4


def test_sglab_run_and_plan_show_the_combined_points(tmp_path: Path) -> None:
    path = tmp_path / "zp.yaml"
    path.write_text(PROTOCOL, encoding="utf-8")
    plan = CliRunner().invoke(cli, ["plan", str(path)])
    assert plan.exit_code == 0, plan.output
    assert "point 1 (mu = 0, hold_s = 0.3, e_des = 3, tag = b)" in plan.output
    assert "point 2 (mu = 2, hold_s = 0.6, e_des = 1, tag = a)" in plan.output
    assert "4 trial(s) (4 points x 1 repeats)" in plan.output
    result = CliRunner().invoke(
        cli, ["run", str(path), "--out", str(tmp_path / "cli"), "--no-report", "--seed", "1"]
    )
    assert result.exit_code == 0, result.output
    assert [{k: r[k] for k in EXPECTED[0]} for r in _summary(tmp_path / "cli")] == EXPECTED
