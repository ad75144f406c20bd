"""``sglab run --resume``: an interrupted or killed sweep continues from its unfinished trials and
ends with the data an uninterrupted run would have written; a changed protocol or rig is refused."""

from __future__ import annotations

import errno
import json
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from softgrip_lab.cli import cli
from softgrip_lab.core.errors import ConfigError, DiskFull, RunInterrupted
from softgrip_lab.protocol.loader import TrialPoint, load_protocol
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.resume import plan_resume, resume_run
from softgrip_lab.run.runner import RunOptions, run_loaded
from softgrip_lab.testing.disk import DiskFillsUp
from softgrip_lab.testing.protocols import f1_grasp_sweep
from softgrip_lab.testing.workers import LONG_AND_SHORT, KillEveryWorker, StallsMidTrial

SWEEP = f1_grasp_sweep("resumable", repeats=2, hold_s=3)


class InterruptAt:
    """Ctrl-C (KeyboardInterrupt) in the middle of trial ``index``."""

    def __init__(self, index: int) -> None:
        self.index = index

    def trial_started(self, tp: TrialPoint) -> None:
        """Nothing."""

    def step_started(self, tp: TrialPoint, label: str, t_s: float) -> None:
        """Interrupt when the trial's hold starts."""
        if tp.index == self.index and label.startswith("wait (hold)"):
            raise KeyboardInterrupt

    def trial_finished(self, tp: TrialPoint, outcome, done: int) -> None:
        """Nothing."""


@pytest.fixture
def protocol(tmp_path) -> Path:
    path = tmp_path / "resumable.yaml"
    path.write_text(SWEEP)
    return path


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("whole")
    (folder / "resumable.yaml").write_text(SWEEP)
    out = folder / "run"
    run_loaded(load_protocol(folder / "resumable.yaml"), RigFile(), "<built-in sim>", out, seed=3)
    return out


def _interrupted(protocol: Path, out: Path, at: int) -> None:
    with pytest.raises(RunInterrupted):
        run_loaded(
            load_protocol(protocol),
            RigFile(),
            "<built-in sim>",
            out,
            options=RunOptions(seed=3, observer=InterruptAt(at)),
        )


def test_resume_after_ctrl_c_redoes_the_cut_trial_and_matches_a_whole_run(
    run_files, protocol, tmp_path, uninterrupted
) -> None:
    out = tmp_path / "run"
    _interrupted(protocol, out, at=2)
    assert json.loads((out / "manifest.json").read_text())["status"] == "aborted"
    plan = plan_resume(out)
    assert [tp.index for tp in plan.todo] == [2, 3, 4, 5]
    run = resume_run(plan, RunOptions())
    assert run.status == "completed"
    assert run_files(out) == run_files(uninterrupted)
    # the cut trial's partial data is kept aside, not deleted
    assert (out / "interrupted" / "002-1" / "samples.csv").is_file()
    resumed = run.manifest.resumed or []
    assert resumed[0].previous_status == "aborted" and resumed[0].trials_left == 4
    assert resumed[0].set_aside == ["interrupted/002-1"]


@pytest.mark.subprocess
def test_resume_with_workers_matches_too(run_files, protocol, tmp_path, uninterrupted) -> None:
    out = tmp_path / "run"
    _interrupted(protocol, out, at=1)
    run = resume_run(plan_resume(out), RunOptions(workers=2))
    assert run.status == "completed" and run_files(out) == run_files(uninterrupted)


def test_a_changed_protocol_is_refused(protocol, tmp_path) -> None:
    out = tmp_path / "run"
    _interrupted(protocol, out, at=1)
    protocol.write_text(SWEEP.replace("duration_s: 3", "duration_s: 4"))
    with pytest.raises(ConfigError, match=r"the protocol .*resumable.yaml changed since the run"):
        plan_resume(out)


def test_a_changed_rig_is_refused(protocol, tmp_path) -> None:
    rig_path = tmp_path / "rig.yaml"
    rig_path.write_text("name: sim\n")
    out = tmp_path / "run"
    with pytest.raises(RunInterrupted):
        run_loaded(
            load_protocol(protocol),
            RigFile(),
            str(rig_path),
            out,
            options=RunOptions(observer=InterruptAt(1)),
        )
    rig_path.write_text("name: sim\nlimits: {max_force_N: 4}\n")
    with pytest.raises(ConfigError, match=r"the rig .*rig.yaml changed since the run started"):
        plan_resume(out)


def test_a_finished_run_has_nothing_to_resume(uninterrupted) -> None:
    with pytest.raises(ConfigError, match="nothing to resume: all 6 trials have ended"):
        plan_resume(uninterrupted)


def test_not_a_run_directory(tmp_path) -> None:
    with pytest.raises(ConfigError, match="not a run directory"):
        plan_resume(tmp_path)


@pytest.mark.skipif(sys.platform == "win32", reason="needs SIGKILL")
@pytest.mark.subprocess
def test_resume_after_kill_9(
    run_files, protocol, tmp_path, uninterrupted, sglab_argv, sglab
) -> None:
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [*sglab_argv, "run", str(protocol), "--out", str(out), "--seed", "3", "--no-report", "-q"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # kill it once two trials are in the summary
        summary = out / "summary.csv"
        if summary.is_file() and summary.read_text().count("\n") >= 3:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert json.loads((out / "manifest.json").read_text())["status"] == "running"
    done = sglab("run", "--resume", out, "--no-report", "-q", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert run_files(out) == run_files(uninterrupted)


def test_cli_refuses_options_that_the_manifest_decides(uninterrupted, sglab, tmp_path) -> None:
    proc = sglab("run", "--resume", uninterrupted, "--seed", "4", cwd=tmp_path)
    assert proc.returncode == 2
    assert "--seed" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.subprocess
def test_a_run_from_before_the_lock_that_is_still_running_is_not_resumed(
    protocol, tmp_path
) -> None:
    out = tmp_path / "run"
    _interrupted(protocol, out, at=1)
    (out / ".sglab.lock").unlink()  # older runs had no lock: the manifest's pid decides
    manifest = json.loads((out / "manifest.json").read_text())
    with subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"]) as other:
        try:  # as if that process were still writing this run
            manifest.update(status="running", pid=other.pid)
            (out / "manifest.json").write_text(json.dumps(manifest))
            with pytest.raises(
                ConfigError, match=f"the run is still running \\(pid {other.pid}\\)"
            ):
                plan_resume(out)
        finally:
            other.kill()
    other.wait()
    assert [tp.index for tp in plan_resume(out).todo] == [1, 2, 3, 4, 5]  # its owner is gone


# -- trials lost to the infrastructure: --retry-failed -----------------------------------------


@pytest.fixture(scope="module")
def lost_run(tmp_path_factory) -> tuple[Path, Path]:
    """A run whose trial 1 was lost with its worker, and the same run uninterrupted."""
    folder = tmp_path_factory.mktemp("lost")
    (folder / "lost.yaml").write_text(LONG_AND_SHORT)
    flag = folder / "stalled"
    loaded = load_protocol(folder / "lost.yaml")
    whole = run_loaded(loaded, RigFile(), "<built-in sim>", folder / "whole", seed=3)
    lost = run_loaded(
        loaded,
        RigFile(),
        "<built-in sim>",
        folder / "lost",
        options=RunOptions(
            seed=3, workers=2, observer=KillEveryWorker(flag), fault=StallsMidTrial(1, str(flag))
        ),
    )
    assert whole.status == "completed" and lost.status == "failed"
    assert list(lost.summary["status"]) == ["completed", "failed", "completed", "completed"]
    return folder / "lost", folder / "whole"


@pytest.mark.subprocess
def test_resume_offers_to_redo_the_trials_the_infrastructure_lost(lost_run) -> None:
    lost, _ = lost_run
    with pytest.raises(
        ConfigError,
        match=r"nothing to resume: all 4 trials have ended; lost "
        r"to the infrastructure: trial 1: worker process died during the trial "
        r"\(exit code -9\) \(--retry-failed redoes them\)",
    ):
        plan_resume(lost)
    plan = plan_resume(lost, retry_failed=True)
    assert [tp.index for tp in plan.todo] == [1]
    assert plan.notes() == [
        "--retry-failed: redoing the trials lost to the infrastructure:",
        "  trial 1: worker process died during the trial (exit code -9)",
    ]


@pytest.mark.subprocess
def test_retry_failed_redoes_them_and_matches_a_whole_run(lost_run, run_files, tmp_path) -> None:
    import shutil

    lost, whole = lost_run
    copy = tmp_path / "copy"
    shutil.copytree(lost, copy)
    run = resume_run(plan_resume(copy, retry_failed=True), RunOptions())
    assert run.status == "completed"
    assert run_files(copy) == run_files(whole)
    assert (copy / "interrupted" / "001-1").is_dir()  # what the dead worker had written, kept
    assert json.loads((copy / "manifest.json").read_text())["resumed"][-1]["retried"] == [1]


def test_a_trial_that_failed_on_its_own_is_not_offered(protocol, tmp_path) -> None:
    protocol.write_text(SWEEP.replace("timeout_s: 20", "timeout_s: 0.2"))
    out = tmp_path / "run"
    run = run_loaded(load_protocol(protocol), RigFile(), "<built-in sim>", out, seed=3)
    assert set(run.summary["status"]) == {"failed"}
    with pytest.raises(ConfigError, match=r"have ended \(sglab report rebuilds"):
        plan_resume(out, retry_failed=True)


@pytest.mark.subprocess
def test_cli_lists_the_lost_trials_and_retry_failed_needs_resume(lost_run, tmp_path) -> None:
    import shutil

    from click.testing import CliRunner

    from softgrip_lab.cli import cli

    lost, _ = lost_run
    copy = tmp_path / "copy"
    shutil.copytree(lost, copy)
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        refused = CliRunner().invoke(cli, ["run", "--resume", str(copy), "-q"])
        assert refused.exit_code == 2 and "--retry-failed redoes them" in refused.output
        alone = CliRunner().invoke(cli, ["run", str(tmp_path / "x.yaml"), "--retry-failed"])
        assert alone.exit_code == 2 and "use it with --resume" in alone.output
        redone = CliRunner().invoke(
            cli, ["run", "--resume", str(copy), "--retry-failed", "-q", "--no-report"]
        )
    finally:
        for s, h in saved.items():
            signal.signal(s, h)
    assert redone.exit_code == 0, redone.output
    assert "redoing the trials lost to the infrastructure" in redone.output
    assert "trial 1: worker process died during the trial" in redone.output


# -- one writer at a time, checked manifests, any working folder (issue 13, section 4) ---------

# ``sglab run`` in this process installs its Ctrl-C handlers: pytest's are put back after
pytestmark = pytest.mark.usefixtures("restore_signal_handlers")


FORK = mp.get_context("fork") if hasattr(os, "fork") else None
TIMEOUT_S = 120  # only a deadlock waits this long


def _resume_when_told(out: str, planned, go) -> None:  # noqa: ANN001 - mp events
    """Plan the resume (which takes the run's lock), say so, and resume once told."""
    plan = plan_resume(Path(out))
    planned.set()
    go.wait(TIMEOUT_S)
    sys.exit(0 if resume_run(plan, RunOptions()).status == "completed" else 1)


@pytest.mark.skipif(FORK is None, reason="needs fork")
@pytest.mark.subprocess
def test_a_second_concurrent_resume_is_refused_and_the_first_completes(
    run_files, protocol, tmp_path, uninterrupted
) -> None:
    out = tmp_path / "run"
    _interrupted(protocol, out, at=2)
    planned, go = FORK.Event(), FORK.Event()
    first = FORK.Process(target=_resume_when_told, args=(str(out), planned, go))
    first.start()
    try:
        assert planned.wait(TIMEOUT_S)
        second = CliRunner().invoke(cli, ["run", "--resume", str(out), "-q", "--no-report"])
    finally:
        go.set()
        first.join(TIMEOUT_S)
    assert second.exit_code == 2, second.output
    assert second.stderr.startswith(f"sglab: run directory {out} is in use by process {first.pid}")
    assert first.exitcode == 0
    assert run_files(out) == run_files(uninterrupted)


def test_resume_works_from_another_folder(
    run_files, protocol, tmp_path, uninterrupted, monkeypatch
) -> None:
    rig = tmp_path / "rig.yaml"
    rig.write_text("name: sim\n")
    monkeypatch.chdir(tmp_path)  # the run is started with paths relative to here
    with pytest.raises(RunInterrupted):
        run_loaded(
            load_protocol(protocol.name),
            RigFile(),
            rig.name,
            Path("run"),
            options=RunOptions(seed=3, observer=InterruptAt(1)),
        )
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["protocol_path"] == str(protocol) and manifest["rig"]["path"] == str(rig)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    result = CliRunner().invoke(
        cli, ["run", "--resume", str(tmp_path / "run"), "-q", "--no-report"]
    )
    assert result.exit_code == 0, result.output
    assert run_files(tmp_path / "run") == run_files(uninterrupted)


def test_a_summary_row_with_other_values_than_its_trial_is_refused(protocol, tmp_path) -> None:
    out = tmp_path / "run"
    _interrupted(protocol, out, at=2)
    summary = out / "summary.csv"
    lines = summary.read_text().splitlines(keepends=True)
    lines[1] = lines[1].replace("0,0,0,", "0,0,4,", 1)  # trial 0 (mu = 0) now says mu = 4
    summary.write_text("".join(lines))
    with pytest.raises(
        ConfigError,
        match=r"summary.csv:2: summary.csv is corrupt: trial 0 has "
        r"mu = '4', but the run's trial 0 has mu = 0",
    ):
        plan_resume(out)


# -- a full disk: vent, manifest failed, exit 1, resumable -------------------------------------


class _FillsUp:
    """A file whose writes fail with ENOSPC after ``room`` writes, as on a full disk."""

    def __init__(self, fh: Any, room: int) -> None:
        self._fh, self._room = fh, room

    def write(self, text: str) -> int:
        """Write, until the disk is full."""
        self._room -= 1
        if self._room < 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return self._fh.write(text)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._fh, name)


def _disk_fills_in_trial(monkeypatch, index: int) -> list[str]:
    """Make trial ``index``'s samples.csv run out of space after 10 rows; returns the vents."""
    import builtins

    from softgrip_lab.data import writer as writer_module
    from softgrip_lab.rig.assembly import Rig

    def fake_open(path, mode="r", *args, **kwargs):  # noqa: ANN001, ANN002, ANN003
        fh = builtins.open(path, mode, *args, **kwargs)
        full = Path(path).name == "samples.csv" and Path(path).parent.name == f"{index:03d}"
        return _FillsUp(fh, 10) if full else fh

    vents: list[str] = []
    safe_state = Rig.safe_state

    def vent(self) -> None:  # noqa: ANN001
        vents.append("vent")
        safe_state(self)

    monkeypatch.setattr(writer_module, "open", fake_open, raising=False)
    monkeypatch.setattr(Rig, "safe_state", vent)
    return vents


def test_a_full_disk_vents_fails_the_run_and_it_resumes_once_there_is_room(
    run_files, protocol, tmp_path, uninterrupted, monkeypatch
) -> None:
    out = tmp_path / "run"
    vents = _disk_fills_in_trial(monkeypatch, 2)
    result = CliRunner().invoke(
        cli, ["run", str(protocol), "--out", str(out), "--seed", "3", "-q", "--no-report"]
    )
    assert result.exit_code == 1, result.output
    (line,) = result.stderr.splitlines()
    assert (
        line.startswith("sglab: no space left on device while writing ")
        and f"sglab run --resume {out}" in line
    )
    assert len(vents) == 3  # trials 0 and 1, and trial 2 where the disk filled up
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "no space left on device" in manifest["reason"]
    assert manifest["trials_done"] == 2 and not (out / ".sglab.reserve").exists()
    events = (out / "trials" / "002" / "events.jsonl").read_text()
    assert "trial_end" not in events  # nothing claims how the cut trial ended
    monkeypatch.undo()  # space freed
    resumed = CliRunner().invoke(cli, ["run", "--resume", str(out), "-q", "--no-report"])
    assert resumed.exit_code == 0, resumed.output
    assert run_files(out) == run_files(uninterrupted)


@pytest.mark.subprocess
def test_a_full_disk_in_a_worker_stops_the_run_and_it_resumes_once_there_is_room(
    run_files, protocol, tmp_path, uninterrupted, monkeypatch
) -> None:
    """The fault travels with the trial jobs: trial 2's worker process finds the disk full."""
    from functools import partial

    from softgrip_lab.run import runner

    out, vents = tmp_path / "run", tmp_path / "vents.log"
    fault = DiskFillsUp(2, vent_log=str(vents))
    monkeypatch.setattr(runner, "RunOptions", partial(RunOptions, fault=fault))
    result = CliRunner().invoke(
        cli,
        [
            "run",
            str(protocol),
            "--out",
            str(out),
            "--seed",
            "3",
            "--workers",
            "2",
            "-q",
            "--no-report",
        ],
    )
    assert result.exit_code == 1, result.output
    (line,) = result.stderr.splitlines()
    assert (
        line.startswith(
            f"sglab: no space left on device while writing {out}/trials/002/samples.csv"
        )
        and f"sglab run --resume {out}" in line
    )
    vented = {int(pid) for pid in vents.read_text().split()}
    assert vented and os.getpid() not in vented  # the worker vented trial 2
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "no space left on device" in manifest["reason"]
    assert manifest["trials_done"] < 6 and not (out / ".sglab.reserve").exists()
    summary = (out / "summary.csv").read_text()
    assert "worker error" not in summary and "infrastructure" not in summary  # no trial after
    assert "trial_end" not in (out / "trials" / "002" / "events.jsonl").read_text()
    monkeypatch.undo()  # space freed
    resumed = CliRunner().invoke(
        cli, ["run", "--resume", str(out), "-q", "--no-report", "--workers", "2"]
    )
    assert resumed.exit_code == 0, resumed.output
    assert run_files(out) == run_files(uninterrupted)


def test_retry_failed_redoes_the_trials_a_full_disk_failed_before_it_stopped_runs(
    run_files, tmp_path, uninterrupted
) -> None:
    """A run recorded before: workers gave each trial after the disk filled up this reason."""
    import shutil

    out = tmp_path / "run"
    shutil.copytree(uninterrupted, out)
    lines = (out / "summary.csv").read_text().splitlines(keepends=True)
    cut = lines[3].split(",")[:3]  # trial 2
    reason = f"worker error: DiskFull: no space left on device while writing {out}/trials/002/x"
    empty = [""] * (len(lines[0].split(",")) - 5)  # the measure and the detection scoring
    lines[3] = ",".join([*cut, "failed", *empty, f'"{reason}"\n'])
    (out / "summary.csv").write_text("".join(lines))
    manifest = json.loads((out / "manifest.json").read_text())
    (out / "manifest.json").write_text(json.dumps({**manifest, "status": "failed"}))
    plan = plan_resume(out, retry_failed=True)
    assert [tp.index for tp in plan.todo] == [2]
    assert plan.notes()[1].startswith("  trial 2: worker error: DiskFull: no space left")
    plan.lock.release()
    resumed = CliRunner().invoke(
        cli, ["run", "--resume", str(out), "--retry-failed", "-q", "--no-report"]
    )
    assert resumed.exit_code == 0, resumed.output
    assert run_files(out) == run_files(uninterrupted)


def test_a_write_error_other_than_a_full_disk_is_still_one_trials_failure(
    protocol, tmp_path
) -> None:
    """Only ENOSPC/EDQUOT stop the run: any other OSError in a worker is that trial's."""
    from softgrip_lab.run.execute import TrialJob, full_disk
    from softgrip_lab.trial.spec import resolve_trial

    loaded = load_protocol(protocol)
    job = TrialJob(resolve_trial(loaded, RigFile(), next(iter(loaded.trials(0))), 0), str(tmp_path))
    assert full_disk(OSError(errno.EIO, "I/O error"), job) is None
    assert full_disk(ValueError("no"), job) is None
    full = full_disk(OSError(errno.ENOSPC, "No space left on device", "x.png"), job)
    assert isinstance(full, DiskFull) and "while writing x.png" in str(full)


@pytest.mark.skipif(
    not sys.platform.startswith("linux") or os.geteuid() != 0,
    reason="mounts a small tmpfs (root on Linux)",
)
@pytest.mark.subprocess
def test_a_really_full_tmpfs_still_records_the_failure(
    run_files, protocol, tmp_path, uninterrupted
) -> None:
    """No injection: a 320 kB file system, 256 kB of it the run's reserve."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if (
        subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=320k", "tmpfs", str(disk)],
            capture_output=True,
            check=False,
        ).returncode
        != 0
    ):
        pytest.skip("mount is not allowed here")
    try:
        out = disk / "run"
        result = CliRunner().invoke(
            cli, ["run", str(protocol), "--out", str(out), "--seed", "3", "-q", "--no-report"]
        )
        assert result.exit_code == 1, result.output
        assert "no space left on device" in result.stderr
        manifest = json.loads((out / "manifest.json").read_text())
        assert manifest["status"] == "failed" and "no space left on device" in manifest["reason"]
        subprocess.run(["mount", "-o", "remount,size=20m", str(disk)], check=True)
        resumed = CliRunner().invoke(cli, ["run", "--resume", str(out), "-q", "--no-report"])
        assert resumed.exit_code == 0, resumed.output
        assert run_files(out) == run_files(uninterrupted)
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)
