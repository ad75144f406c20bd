"""examples/protocols/pullout_zip_points.yaml validates and runs on the twin as its comments
say: the zipped slope and timeout with each listed (mu, speed) point, zip outer, points inner."""

from __future__ import annotations

import csv
from pathlib import Path

from click.testing import CliRunner

from softgrip_lab.cli import cli

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "protocols" / "pullout_zip_points.yaml"


def test_the_zip_points_example_runs_every_point_in_order(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = CliRunner().invoke(cli, ["run", str(EXAMPLE), "--out", str(out), "--no-report"])
    assert result.exit_code == 0, result.output
    with (out / "summary.csv").open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    names = ("slope_deg_s", "timeout_s", "mu", "speed_mm_s")
    assert [tuple(r[n] for n in names) for r in rows] == [
        (slope, timeout, mu, speed)
        for slope, timeout in (("4.0", "60"), ("2.0", "120"))
        for mu, speed in (("1", "50"), ("3", "20"), ("5", "50"))
    ]
    assert all(r["status"] == "completed" and float(r["peak_pullout_N"]) > 0.3 for r in rows)
