"""``sglab report`` on a live run (manifest ``running``) through the command line: the run's own
records (summary.csv, the manifest, every trial's files) are not touched, so the runner's later
rows still go to the file ``--resume`` reads (issue 13, section 4)."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from multiprocessing.process import BaseProcess
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from softgrip_lab.cli import cli
from softgrip_lab.data.runlock import LOCK_NAME, RunLock, lock_holder
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.runner import run_loaded
from softgrip_lab.testing.protocols import f1_grasp_sweep

SWEEP = f1_grasp_sweep("live", mu=(0, 3), hold_s=1)
RECORDS = ("summary.csv", "manifest.json", "protocol.yaml", "trials")


def _records(run: Path) -> dict[str, tuple[int, int, bytes]]:
    files = [p for name in RECORDS for p in [run / name, *(run / name).rglob("*")] if p.is_file()]
    return {
        str(p.relative_to(run)): (p.stat().st_ino, p.stat().st_mtime_ns, p.read_bytes())
        for p in files
    }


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


# -- the run's lock: report is a writer too (issue 13, section 4) --------------------------------

FORK = mp.get_context("fork") if hasattr(os, "fork") else None
TIMEOUT_S = 120  # only a hung child waits this long


def _finished(tmp_path: Path) -> tuple[Path, bytes]:
    """A finished run whose summary.csv a report would rewrite (trial 0's grip_N edited); the
    rows the run wrote."""
    run = tmp_path / "run"
    run_loaded(load_protocol_text(SWEEP, "live.yaml"), RigFile(), "<built-in sim>", run)
    written = (run / "summary.csv").read_bytes()
    header, row0, *rest = written.decode().splitlines(keepends=True)
    cells = row0.split(",")
    cells[4] = "0.5"  # trial,repeat,mu,status,grip_N,reason
    (run / "summary.csv").write_text("".join([header, ",".join(cells), *rest]))
    return run, written


def _hold(run: str, locked: Any, done: Any) -> None:
    """Hold the run's lock as a run or resume in progress does, until told."""
    lock = RunLock.acquire(run)
    locked.set()
    done.wait(TIMEOUT_S)
    lock.release()


@contextmanager
def _holding(target: Callable[[str, Any, Any], None], run: Path) -> Iterator[BaseProcess]:
    """``target(run, locked, done)`` in a forked process, inside once it has set ``locked``;
    ``done`` is set and the process joined on the way out."""
    locked, done = FORK.Event(), FORK.Event()
    child = FORK.Process(target=target, args=(str(run), locked, done))
    child.start()
    try:
        assert locked.wait(TIMEOUT_S)
        yield child
    finally:
        done.set()
        child.join(TIMEOUT_S)


@pytest.mark.skipif(FORK is None, reason="needs fork")
@pytest.mark.subprocess
@pytest.mark.slow
def test_report_while_a_run_holds_the_lock_only_reads_and_names_it(tmp_path: Path) -> None:
    run, written = _finished(tmp_path)
    before = _records(run)
    with _holding(_hold, run) as holder:
        result = CliRunner().invoke(cli, ["report", str(run)])
    assert result.exit_code == 0, result.output
    assert _records(run) == before  # summary.csv and the manifest as they were
    busy = [line for line in result.stderr.splitlines() if "in use" in line]
    assert busy == [
        (
            f"report: run directory {run} is in use by process {holder.pid} (a run or "
            "resume in progress): summary.csv and manifest.json are left as they are; "
            "trials missing from summary.csv are rebuilt in this report only"
        )
    ]
    again = CliRunner().invoke(cli, ["report", str(run)])  # the holder has ended
    assert again.exit_code == 0 and "in use" not in again.output
    assert (run / "summary.csv").read_bytes() == written
    assert lock_holder(run) is None  # released when the report ended


def _report_holding(run: str, locked: Any, done: Any) -> None:
    """Run a report that stops, holding the lock, just before it rewrites summary.csv."""
    from softgrip_lab.report import rebuild

    write = rebuild.write_text_atomic

    def paused(path: Path, text: str) -> None:
        locked.set()
        done.wait(TIMEOUT_S)
        write(path, text)

    rebuild.write_text_atomic = paused  # type: ignore[assignment]  # this child's only
    rebuild.rebuild_reports(Path(run))


@pytest.mark.skipif(FORK is None, reason="needs fork")
@pytest.mark.subprocess
def test_a_resume_while_a_report_rewrites_the_summary_is_refused(tmp_path: Path) -> None:
    run, written = _finished(tmp_path)
    with _holding(_report_holding, run) as report:
        assert lock_holder(run) == str(report.pid)
        resumed = CliRunner().invoke(cli, ["run", "--resume", str(run), "-q", "--no-report"])
    assert resumed.exit_code == 2, resumed.output
    assert f"run directory {run} is in use by process {report.pid}" in resumed.output
    assert report.exitcode == 0 and (run / "summary.csv").read_bytes() == written
    assert lock_holder(run) is None


def test_report_on_a_run_from_before_the_lock_still_rewrites_it(tmp_path: Path) -> None:
    run, written = _finished(tmp_path)
    (run / LOCK_NAME).unlink()
    result = CliRunner().invoke(cli, ["report", str(run)])
    assert result.exit_code == 0, result.output
    assert (run / "summary.csv").read_bytes() == written
    assert not (run / LOCK_NAME).exists()  # --resume still sees a run from before the lock


def test_report_on_a_run_it_cannot_lock_for_writing_still_reads_it(
    tmp_path: Path, monkeypatch
) -> None:
    """A read-only copy (an archive): the lock file cannot be opened for writing; report reads."""
    run, written = _finished(tmp_path)
    (run / "summary.csv").write_bytes(written)
    real_open = os.open

    def read_only(path: Any, flags: int, *args: Any) -> int:
        if str(path).endswith(LOCK_NAME) and flags & os.O_RDWR:
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, flags, *args)

    monkeypatch.setattr(os, "open", read_only)
    result = CliRunner().invoke(cli, ["report", str(run)])
    assert result.exit_code == 0, result.output
    assert "in use" not in result.output and (run / "summary.csv").read_bytes() == written
