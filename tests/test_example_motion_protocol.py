"""examples/protocols/preshape_grip_open.yaml validates and runs on the twin as its comments say."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
from click.testing import CliRunner

from softgrip_lab.cli import cli

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "protocols" / "preshape_grip_open.yaml"


def _at_end_of(trial: Path, step_id: str) -> pd.Series:
    """The samples.csv row of the tick in which the step with this id ended."""
    events = [json.loads(line) for line in (trial / "events.jsonl").read_text().splitlines()]
    end = next(e for e in events if e["event"] == "step_end" and e["id"] == step_id)
    return pd.read_csv(trial / "samples.csv").set_index("t_s").loc[end["t_s"]]


def test_the_motion_example_validates() -> None:
    result = CliRunner().invoke(cli, ["validate", str(EXAMPLE)])
    assert result.exit_code == 0, result.output
    assert "1 of 1 protocols valid" in result.output


def test_the_motion_example_runs_every_point_to_completion(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = CliRunner().invoke(cli, ["run", str(EXAMPLE), "--out", str(out), "--no-report", "-q"])
    assert result.exit_code == 0, result.output
    summary = pd.read_csv(out / "summary.csv")
    assert summary["status"].tolist() == ["completed", "completed"]
    assert summary["mu"].tolist() == [2, 4]
    assert (summary["grip_force_N"] > 0).all()
    for i in range(2):
        trial = out / "trials" / f"{i:03d}"
        preshaped = _at_end_of(trial, "preshape")
        assert abs(preshaped["F1_y_deg"] - 15) <= 1 and abs(preshaped["F2_y_deg"] - 15) <= 1
        gripped = _at_end_of(trial, "grip")
        assert gripped["F_N"] > 0.08 and gripped["F1_mode"] == "force"
        assert abs(_at_end_of(trial, "open")["F1_y_deg"] - 10) <= 1
        samples = pd.read_csv(trial / "samples.csv")
        assert samples["F2_ref_deg"].iloc[-1] == 0  # the falling ramp reached 0 deg
