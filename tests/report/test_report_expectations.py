"""The report of a run whose expectations failed: a page lists them with value and bound;
stats.csv keeps to the measures; ``sglab report`` rebuilds summary.csv to the same bytes."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from click.testing import CliRunner

from softgrip_lab.cli import cli
from softgrip_lab.report.expectations import expect_frame, expect_pages
from softgrip_lab.report.view import load_view

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "protocols" / "grasp_ratio.yaml"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The example at one sweep point, twice, with a ratio band no trial can meet."""
    text = EXAMPLE.read_text(encoding="utf-8")
    text = text.replace("mu: [2, 3, 4]", "mu: [2]").replace(
        "ratio: {approx: 2.3, rel: 0.25}", "ratio: {max: 0}"
    )
    folder = tmp_path_factory.mktemp("expect_report")
    (folder / "p.yaml").write_text(text, encoding="utf-8")
    result = CliRunner().invoke(cli, ["run", str(folder / "p.yaml"), "--out", str(folder / "r")])
    assert result.exit_code == 1, result.output
    return folder / "r"


def _summary(run: Path) -> list[dict[str, str]]:
    with (run / "summary.csv").open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_the_failed_expectations_table_has_value_and_bound(run_dir: Path) -> None:
    rows = _summary(run_dir)
    frame = expect_frame(load_view(run_dir))
    assert frame.to_dict("records") == [
        {
            "trial": int(r["trial"]),
            "mu": 2,
            "measure": "ratio",
            "value": f"{float(r['ratio']):.6g}",
            "expected": "max 0",
        }
        for r in rows
    ]
    (page,) = expect_pages(load_view(run_dir))
    texts = [t.get_text() for t in page.texts]
    assert "Failed expectations" in texts and "2 expectation(s) failed in 2 trial(s)." in texts


def test_stats_keep_to_the_measures(run_dir: Path) -> None:
    with (run_dir / "stats.csv").open(newline="", encoding="utf-8") as fh:
        measures = {r["measure"] for r in csv.DictReader(fh)}
    assert measures == {"Fy_F1_N", "Fy_both_N", "F1_contact_bending_deg", "ratio", "Fy_per_mu_N"}
    assert (run_dir / "report.pdf").stat().st_size > 0


def test_sglab_report_rebuilds_the_same_summary(run_dir: Path) -> None:
    before = (run_dir / "summary.csv").read_bytes()
    result = CliRunner().invoke(cli, ["report", str(run_dir)])
    assert result.exit_code == 0, result.output
    assert (run_dir / "summary.csv").read_bytes() == before
    assert [r["expect_failed"] for r in _summary(run_dir)] == ["ratio", "ratio"]


def test_a_run_without_expect_has_no_such_page(tmp_path: Path) -> None:
    text = EXAMPLE.read_text(encoding="utf-8")
    text = text[: text.index("\nexpect:\n") + 1].replace("mu: [2, 3, 4]", "mu: [2]")
    (tmp_path / "p.yaml").write_text(text.replace("repeats: 2", "repeats: 1"), encoding="utf-8")
    args = ["run", str(tmp_path / "p.yaml"), "--out", str(tmp_path / "r"), "--no-report"]
    assert CliRunner().invoke(cli, args).exit_code == 0
    assert expect_pages(load_view(tmp_path / "r")) == []
