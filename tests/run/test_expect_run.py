"""Derived measures and ``expect:`` through the real engine on the twin (``sglab run``).

The example protocol (examples/protocols/grasp_ratio.yaml) runs as shipped (every expectation
holds: exit 0) and with its ratio band narrowed so that some trials fall outside it: those
still complete and keep their data, summary.csv names them in ``expect_failed``, their events
say the value and the bound, and ``sglab run`` exits 1 with the run directory complete. Every
number is checked against numpy on the run's own summary.csv.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner, Result

from softgrip_lab.cli import cli
from softgrip_lab.protocol.expectations import Expectation

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "protocols" / "grasp_ratio.yaml"
SHIPPED_BAND = "ratio: {approx: 2.3, rel: 0.25}"
NARROW_BAND = "ratio: {approx: 2.3, rel: 0.05}"


def _run(protocol: Path, out: Path, *extra: str) -> Result:
    return CliRunner().invoke(cli, ["run", str(protocol), "--out", str(out), "-q", *extra])


def _rows(run_dir: Path) -> list[dict[str, str]]:
    with (run_dir / "summary.csv").open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _column(rows: list[dict[str, str]], name: str) -> np.ndarray:
    return np.array([float(r[name]) for r in rows])


@pytest.fixture(scope="module")
def narrow(tmp_path_factory: pytest.TempPathFactory) -> tuple[Result, Path]:
    """The example with a narrow ratio band, run without reports."""
    text = EXAMPLE.read_text(encoding="utf-8")
    assert SHIPPED_BAND in text
    folder = tmp_path_factory.mktemp("narrow")
    protocol = folder / "narrow.yaml"
    protocol.write_text(text.replace(SHIPPED_BAND, NARROW_BAND), encoding="utf-8")
    return _run(protocol, folder / "run", "--no-report"), folder / "run"


def test_derived_measures_match_numpy_on_the_summary(narrow: tuple[Result, Path]) -> None:
    _, run_dir = narrow
    rows = _rows(run_dir)
    assert len(rows) == 6 and {r["status"] for r in rows} == {"completed"}
    both, alone = _column(rows, "Fy_both_N"), _column(rows, "Fy_F1_N")
    np.testing.assert_allclose(_column(rows, "ratio"), both / alone, rtol=1e-12)
    np.testing.assert_allclose(_column(rows, "Fy_per_mu_N"), both / _column(rows, "mu"), rtol=1e-12)


def test_failed_expectations_are_marked_and_the_run_is_complete(
    narrow: tuple[Result, Path],
) -> None:
    result, run_dir = narrow
    rows = _rows(run_dir)
    ratio, bend = _column(rows, "ratio"), _column(rows, "F1_contact_bending_deg")
    per_mu = _column(rows, "Fy_per_mu_N")
    outside = [
        [
            name
            for name, bad in (("F1_contact_bending_deg", b), ("ratio", r), ("Fy_per_mu_N", p))
            if bad
        ]
        for b, r, p in zip(
            (bend < 20) | (bend > 40),
            np.abs(ratio - 2.3) > 0.05 * 2.3,
            np.abs(per_mu - 0.03) > 0.01,
            strict=True,
        )
    ]
    assert [r["expect_failed"].split(";") if r["expect_failed"] else [] for r in rows] == outside
    failing = [i for i, names in enumerate(outside) if names]
    assert failing and len(failing) < len(rows)  # the narrow band splits the trials
    assert result.exit_code == 1, result.output
    assert result.stdout.splitlines()[-1] == str(run_dir)
    manifest = json.loads((run_dir / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["status"] == "completed" and manifest["trials_done"] == 6
    assert f"{sum(map(len, outside))} expectation(s) failed" in result.stderr
    first = failing[0]
    assert f"trial {first} (mu={rows[first]['mu']}): ratio = " in result.stderr
    assert "expected approx 2.3 (rel 0.05): 2.185..2.415" in result.stderr


def test_each_failed_expectation_is_an_event_with_its_value_and_bound(
    narrow: tuple[Result, Path],
) -> None:
    _, run_dir = narrow
    band = Expectation(approx=2.3, rel=0.05)
    for row in _rows(run_dir):
        lines = (run_dir / "trials" / f"{int(row['trial']):03d}" / "events.jsonl").read_text()
        events = [json.loads(line) for line in lines.splitlines()]
        found = [e for e in events if e["event"] == "expect_failed"]
        assert [e["measure"] for e in found] == [n for n in row["expect_failed"].split(";") if n]
        for event in found:
            assert event["value"] == float(row[event["measure"]])
            if event["measure"] == "ratio":
                assert not band.holds(event["value"])
                assert event["bound"] == "approx 2.3 (rel 0.05): 2.185..2.415"


def test_the_shipped_example_meets_its_expectations(tmp_path: Path) -> None:
    result = _run(EXAMPLE, tmp_path / "run", "--no-report")
    assert result.exit_code == 0, result.output
    rows = _rows(tmp_path / "run")
    assert [r["expect_failed"] for r in rows] == [""] * 6
    np.testing.assert_allclose(
        _column(rows, "ratio"), _column(rows, "Fy_both_N") / _column(rows, "Fy_F1_N")
    )


def test_a_protocol_without_expect_has_no_expect_failed_column(tmp_path: Path) -> None:
    text = EXAMPLE.read_text(encoding="utf-8")
    text = text[: text.index("\nexpect:\n") + 1]  # measures (derived ones too) stay
    protocol = tmp_path / "plain.yaml"
    protocol.write_text(text.replace("repeats: 2", "repeats: 1"), encoding="utf-8")
    result = _run(protocol, tmp_path / "run", "--no-report")
    assert result.exit_code == 0, result.output
    header = (tmp_path / "run" / "summary.csv").read_text(encoding="utf-8").splitlines()[0]
    columns = header.split(",")
    assert "expect_failed" not in columns and columns[-1] == "reason"
    assert columns.index("Fy_per_mu_N") == columns.index("ratio") + 1  # the measures stay
    assert "expect_failed" not in (tmp_path / "run" / "trials" / "000" / "events.jsonl").read_text()


@pytest.mark.subprocess
def test_worker_processes_give_the_same_summary_and_events(
    narrow: tuple[Result, Path], tmp_path: Path
) -> None:
    _, run_dir = narrow
    protocol = tmp_path / "narrow.yaml"
    protocol.write_text((run_dir / ".." / "narrow.yaml").read_text(encoding="utf-8"))
    result = _run(protocol, tmp_path / "run", "--no-report", "--workers", "2")
    assert result.exit_code == 1, result.output
    assert (tmp_path / "run" / "summary.csv").read_bytes() == (run_dir / "summary.csv").read_bytes()
    for trial in ("000", "003"):
        ours = (tmp_path / "run" / "trials" / trial / "events.jsonl").read_bytes()
        assert ours == (run_dir / "trials" / trial / "events.jsonl").read_bytes()


def test_derived_measures_read_set_values_and_the_sweep_point(tmp_path: Path) -> None:
    text = EXAMPLE.read_text(encoding="utf-8")
    text = text[: text.index("\nexpect:\n") + 1].replace("repeats: 2", "repeats: 1")
    text = text.replace("  slope_deg_s: 4.0\n", "  slope_deg_s: 4.0\n  scale: 1\n")
    text += '  scaled:\n    expr: "Fy_both_N * scale + mu"\n'
    protocol = tmp_path / "scaled.yaml"
    protocol.write_text(text, encoding="utf-8")
    result = _run(protocol, tmp_path / "run", "--no-report", "--set", "scale=3")
    assert result.exit_code == 0, result.output
    rows = _rows(tmp_path / "run")
    assert len(rows) == 3
    np.testing.assert_allclose(
        _column(rows, "scaled"), _column(rows, "Fy_both_N") * 3 + _column(rows, "mu")
    )
