"""``sglab report`` only reads an unfinished run: after a report, ``--resume`` still redoes the
trial a kill -9 cut short and ends with an uninterrupted run's data; on a live run the report
leaves summary.csv (the very file the runner appends to) alone."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from click.testing import CliRunner

from softgrip_lab.cli import cli
from softgrip_lab.protocol.loader import load_protocol
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.resume import plan_resume
from softgrip_lab.run.runner import run_loaded
from softgrip_lab.testing.protocols import f1_grasp_sweep

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs SIGKILL and SIGSTOP")

# Long holds (about 0.2 s of wall time per trial on the twin) so that a kill lands mid-trial.
SWEEP = f1_grasp_sweep("report_then_resume", repeats=2, hold_s=200)
SEED = 3


@pytest.fixture(scope="module")
def protocol(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("proto") / "report_then_resume.yaml"
    path.write_text(SWEEP)
    return path


@pytest.fixture(scope="module")
def uninterrupted(protocol, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("whole") / "run"
    run_loaded(load_protocol(protocol), RigFile(), "<built-in sim>", out, seed=SEED)
    return out


def _rows(out: Path) -> int:
    summary = out / "summary.csv"
    return summary.read_text().count("\n") - 1 if summary.is_file() else 0


def _cut_trials(out: Path) -> list[int]:
    """Trials that started (trial_start written) but have no trial_end."""
    cut = []
    for folder in sorted((out / "trials").glob("[0-9][0-9][0-9]")):
        events = (
            (folder / "events.jsonl").read_text() if (folder / "events.jsonl").is_file() else ""
        )
        if '"trial_start"' in events and '"trial_end"' not in events:
            cut.append(int(folder.name))
    return cut


def _start(sglab_argv: list[str], protocol: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [
            *sglab_argv,
            "run",
            str(protocol),
            "--out",
            str(out),
            "--seed",
            str(SEED),
            "--no-report",
            "-q",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def _stopped_mid_trial(
    sglab_argv: list[str], protocol: Path, out: Path, rows: int = 2
) -> subprocess.Popen:
    """A run stopped (SIGSTOP) with ``rows`` summary rows or more and a trial under way."""
    proc = _start(sglab_argv, protocol, out)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if _rows(out) >= rows:
            proc.send_signal(signal.SIGSTOP)
            if _cut_trials(out):
                return proc
            proc.send_signal(signal.SIGCONT)  # between two trials: let it start the next
        time.sleep(0.005)
    proc.kill()
    proc.wait()
    pytest.fail("the run never showed a trial under way")


def _report(out: Path) -> None:
    result = CliRunner().invoke(cli, ["report", str(out)], catch_exceptions=False)
    assert result.exit_code == 0, result.output


@pytest.mark.subprocess
def test_report_of_a_killed_run_does_not_change_what_resume_redoes(
    protocol, uninterrupted, tmp_path, sglab_argv, run_files: Callable[[Path], dict[str, bytes]]
) -> None:
    out = tmp_path / "run"
    proc = _stopped_mid_trial(sglab_argv, protocol, out)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    cut = _cut_trials(out)
    assert json.loads((out / "manifest.json").read_text())["status"] == "running"
    todo_before = [tp.index for tp in plan_resume(out).todo]
    summary_before = (out / "summary.csv").read_bytes()
    assert cut[0] in todo_before

    _report(out)
    assert (out / "report.pdf").is_file()  # the report is written...
    assert (out / "summary.csv").read_bytes() == summary_before  # ...but not into the run's data
    assert [tp.index for tp in plan_resume(out).todo] == todo_before

    result = CliRunner().invoke(
        cli, ["run", "--resume", str(out), "--no-report", "-q"], catch_exceptions=False
    )
    assert result.exit_code == 0, result.output
    assert run_files(out) == run_files(uninterrupted)


@pytest.mark.subprocess
def test_report_of_a_live_run_only_reads_its_data(
    protocol, uninterrupted, tmp_path, sglab_argv, run_files: Callable[[Path], dict[str, bytes]]
) -> None:
    out = tmp_path / "run"
    proc = _stopped_mid_trial(sglab_argv, protocol, out)  # alive, its summary.csv open to append
    try:
        summary = out / "summary.csv"
        inode, content = summary.stat().st_ino, summary.read_bytes()
        manifest = (out / "manifest.json").read_bytes()
        _report(out)
        assert summary.stat().st_ino == inode
        assert summary.read_bytes() == content
        assert (out / "manifest.json").read_bytes() == manifest
        assert (out / "stats.csv").is_file()
    finally:
        proc.send_signal(signal.SIGCONT)
    assert proc.wait(timeout=120) == 0
    # the rows the runner appended after the report reached the run's summary.csv
    assert run_files(out) == run_files(uninterrupted)


@pytest.mark.subprocess
def test_report_of_a_ctrl_c_run_leaves_the_cut_trial_to_resume(
    protocol, tmp_path, sglab_argv
) -> None:
    out = tmp_path / "run"
    proc = _stopped_mid_trial(sglab_argv, protocol, out, rows=1)
    proc.send_signal(signal.SIGINT)
    proc.send_signal(signal.SIGCONT)
    assert proc.wait(timeout=60) == 130
    assert json.loads((out / "manifest.json").read_text())["status"] == "aborted"
    todo_before = [tp.index for tp in plan_resume(out).todo]
    summary_before = (out / "summary.csv").read_bytes()
    _report(out)
    assert (out / "summary.csv").read_bytes() == summary_before
    assert [tp.index for tp in plan_resume(out).todo] == todo_before


def test_report_of_a_finished_run_rewrites_nothing_when_nothing_changed(
    uninterrupted, tmp_path
) -> None:
    summary = uninterrupted / "summary.csv"
    inode, content = summary.stat().st_ino, summary.read_bytes()
    _report(uninterrupted)
    assert summary.stat().st_ino == inode and summary.read_bytes() == content
    assert os.path.getsize(uninterrupted / "stats.csv") > 0
