"""``sglab report`` and summary.csv: it rewrites an ended run's rows from the trials' data, but
never adds a trial the run did not record, never rewrites a running run's table, and keeps the
recorded row of a trial that never ended (its worker died)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.report.rebuild import rebuild_reports
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.runner import run_loaded
from softgrip_lab.testing.protocols import f1_grasp_sweep

SWEEP = f1_grasp_sweep("rebuild", mu=(0, 3), hold_s=2)


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("rebuild") / "run"
    run_loaded(load_protocol_text(SWEEP, "rebuild.yaml"), RigFile(), "<built-in sim>", out)
    return out


@pytest.fixture
def copy(finished, tmp_path) -> Path:
    out = tmp_path / "copy"
    shutil.copytree(finished, out)
    return out


def _set_status(run: Path, status: str) -> None:
    manifest = json.loads((run / "manifest.json").read_text())
    manifest["status"] = status
    (run / "manifest.json").write_text(json.dumps(manifest))


def _drop_trial_end(run: Path, index: int) -> None:
    events = run / "trials" / f"{index:03d}" / "events.jsonl"
    kept = [ln for ln in events.read_text().splitlines(keepends=True) if '"trial_end"' not in ln]
    events.write_text("".join(kept))


def _lines(run: Path) -> list[str]:
    return (run / "summary.csv").read_text().splitlines()


def test_a_stopped_run_with_trials_left_is_only_read(copy) -> None:
    _set_status(copy, "aborted")
    lines = _lines(copy)
    summary = copy / "summary.csv"
    summary.write_text("\n".join(lines[:2]) + "\n")  # trial 1 was never recorded
    inode, before = summary.stat().st_ino, summary.read_bytes()
    notes = rebuild_reports(copy)
    assert summary.stat().st_ino == inode and summary.read_bytes() == before
    assert any("unfinished (1 of 2 trials in summary.csv" in n for n in notes), notes


def test_a_running_run_is_only_read(copy) -> None:
    _set_status(copy, "running")
    (copy / "summary.csv").unlink()
    notes = rebuild_reports(copy)
    assert not (copy / "summary.csv").exists()
    assert any("has not ended" in n and "--resume" in n for n in notes), notes


def test_the_row_of_a_trial_whose_worker_died_is_kept(copy) -> None:
    _set_status(copy, "failed")
    lines = _lines(copy)
    empty = "," * (len(lines[0].split(",")) - 4)  # the measures' and detection's, empty
    lost = f"1,,3,failed{empty}worker process died during the trial (exit code -9)"
    (copy / "summary.csv").write_text("\n".join([*lines[:2], lost]) + "\n")
    _drop_trial_end(copy, 1)
    before = (copy / "summary.csv").read_bytes()
    rebuild_reports(copy)
    assert (copy / "summary.csv").read_bytes() == before


def test_a_completed_row_whose_trial_has_no_end_is_marked_aborted(copy) -> None:
    _drop_trial_end(copy, 1)
    rebuild_reports(copy)
    last = _lines(copy)[-1].split(",")
    assert last[0] == "1" and last[3] == "aborted"


def test_a_finished_run_with_its_summary_lost_gets_it_back(copy, finished) -> None:
    (copy / "summary.csv").unlink()
    rebuild_reports(copy)
    assert (copy / "summary.csv").read_bytes() == (finished / "summary.csv").read_bytes()
