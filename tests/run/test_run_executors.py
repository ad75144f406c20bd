"""Executors: 1 worker, N worker processes and Dask give byte-identical trial data; a worker that
dies costs its own trial only; hardware rigs refuse parallel trials."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from softgrip_lab.core.errors import ConfigError, DiskFull
from softgrip_lab.data.manifest import ExecutorRecord
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.runner import RunOptions, run_loaded
from softgrip_lab.testing.disk import DiskFillsUp
from softgrip_lab.testing.protocols import f1_grasp_sweep
from softgrip_lab.testing.workers import (
    LONG_AND_SHORT,
    PATIENT_RIG,
    KillEveryWorker,
    StallsMidTrial,
    descendants,
    long_trials,
    running,
)

SWEEP = f1_grasp_sweep("short_sweep", repeats=2, hold_s=2)


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("serial") / "run"
    run = run_loaded(load_protocol_text(SWEEP), RigFile(), "<built-in sim>", out, seed=7)
    assert run.status == "completed" and len(run.summary) == 6
    return out


@pytest.mark.subprocess
def test_worker_processes_give_byte_identical_data(run_files, serial_run, tmp_path) -> None:
    run = run_loaded(
        load_protocol_text(SWEEP),
        RigFile(),
        "<built-in sim>",
        tmp_path / "run",
        options=RunOptions(seed=7, workers=2),
    )
    assert run.status == "completed"
    assert run.manifest.executor == ExecutorRecord(kind="local", workers=2)
    assert run_files(tmp_path / "run") == run_files(serial_run)


@pytest.mark.subprocess
def test_dask_gives_byte_identical_data(run_files, serial_run, tmp_path) -> None:
    pytest.importorskip("distributed")
    run = run_loaded(
        load_protocol_text(SWEEP),
        RigFile(),
        "<built-in sim>",
        tmp_path / "run",
        options=RunOptions(seed=7, workers=2, executor="dask"),
    )
    assert run.status == "completed"
    assert run_files(tmp_path / "run") == run_files(serial_run)


@pytest.mark.subprocess
def test_a_full_disk_in_a_dask_task_stops_the_run(run_files, serial_run, tmp_path) -> None:
    pytest.importorskip("distributed")
    out = tmp_path / "run"
    with pytest.raises(DiskFull, match="no space left on device while writing .*/trials/003/"):
        run_loaded(
            load_protocol_text(SWEEP),
            RigFile(),
            "<built-in sim>",
            out,
            options=RunOptions(seed=7, workers=2, executor="dask", fault=DiskFillsUp(3)),
        )
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "no space left on device" in manifest["reason"]
    assert "DiskFull" not in (out / "summary.csv").read_text()  # no trial recorded it


@pytest.mark.subprocess
def test_another_seed_gives_other_data(run_files, serial_run, tmp_path) -> None:
    run_loaded(
        load_protocol_text(SWEEP),
        RigFile(),
        "<built-in sim>",
        tmp_path / "run",
        options=RunOptions(seed=8, workers=2),
    )
    assert (
        run_files(tmp_path / "run")["trials/000/samples.csv"]
        != run_files(serial_run)["trials/000/samples.csv"]
    )


@pytest.mark.subprocess
def test_a_dead_worker_fails_its_trial_and_the_others_go_on(tmp_path) -> None:
    flag = tmp_path / "stalled"
    observer = KillEveryWorker(flag)
    run = run_loaded(
        load_protocol_text(LONG_AND_SHORT),
        RigFile(),
        "<built-in sim>",
        tmp_path / "run",
        options=RunOptions(workers=2, observer=observer, fault=StallsMidTrial(1, str(flag))),
    )
    assert len(observer.killed) == 2
    status = dict(zip(run.summary["trial"], run.summary["status"]))
    # the busy worker's trial is lost; the idle one is replaced before it gets trial 2
    assert status == {0: "completed", 1: "failed", 2: "completed", 3: "completed"}
    reason = run.summary["reason"][1]
    assert reason == "infrastructure failure: worker process died during the trial (exit code -9)"
    assert run.status == "failed" and run.manifest.reason == "1 of 4 trials did not complete"
    assert observer.finished == [1, 2, 3, 4]  # the progress bar counts every trial
    assert (tmp_path / "run" / "trials" / "002" / "samples.csv").is_file()


@pytest.mark.subprocess
def test_on_failure_stop_starts_no_new_trial_after_a_failure(tmp_path) -> None:
    text = SWEEP.replace("timeout_s: 20", "timeout_s: 0.5") + "on_failure: stop\n"
    run = run_loaded(
        load_protocol_text(text),
        RigFile(),
        "<built-in sim>",
        tmp_path / "run",
        options=RunOptions(workers=2),
    )
    # both workers had a trial when the first failed; no third one was handed out
    assert len(run.summary) == 2 and run.status == "failed"
    assert "on_failure: stop" in run.manifest.reason and "4 trials not run" in run.manifest.reason


def test_hardware_rigs_refuse_parallel_trials(tmp_path) -> None:
    rig = RigFile(clock="realtime", name="lab")
    with pytest.raises(ConfigError, match="rig 'lab' runs on hardware"):
        run_loaded(
            load_protocol_text(SWEEP),
            rig,
            "lab.yaml",
            tmp_path / "run",
            options=RunOptions(workers=2),
        )
    assert not (tmp_path / "run").exists()  # refused before anything was written


VARIED = SWEEP.replace("name: short_sweep", "name: varied_sweep").replace(
    "object:",
    "vary:\n  samples: 2\n  parameters:\n"
    "    sim.finger_object_mu_kinetic: {dist: lognormal, median: 1, sigma: 0.15, apply: scale}\n"
    "    object.x_mm: {dist: normal, mean: 0, sd: 1.5, low: -4, high: 4, apply: add}\n"
    "object:",
    1,
)


@pytest.mark.subprocess
def test_a_robustness_study_draws_per_trial_and_parallel_runs_match(run_files, tmp_path) -> None:
    runs = {}
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        runs[workers] = run_loaded(
            load_protocol_text(VARIED),
            RigFile(),
            "<built-in sim>",
            out,
            options=RunOptions(seed=5, workers=workers),
        )
    assert run_files(tmp_path / "w1") == run_files(tmp_path / "w2")
    summary = runs[1].summary
    assert len(summary) == 12 and set(summary["status"]) == {"completed"}
    assert runs[1].manifest.varied == ["sim.finger_object_mu_kinetic", "object.x_mm"]
    # the draws reached the twin: each sample ran at its own friction and position
    x = summary["object.x_mm"]
    assert x.between(-4, 4).all() and x.nunique() >= 2
    assert summary["sim.finger_object_mu_kinetic"].nunique() >= 2


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.subprocess
def test_a_fault_naming_a_trial_hits_that_trial_only(tmp_path, workers) -> None:
    from softgrip_lab.rig.fault_schedule import with_faults

    rig = with_faults(RigFile(), ["loadcell:status_fault@1,trials=3"])
    run = run_loaded(
        load_protocol_text(SWEEP),
        rig,
        "<built-in sim>",
        tmp_path / "run",
        options=RunOptions(workers=workers),
    )
    status = dict(zip(run.summary["trial"], run.summary["status"]))
    assert status == {
        0: "completed",
        1: "completed",
        2: "completed",
        3: "aborted",
        4: "completed",
        5: "completed",
    }
    assert "status" in run.summary["reason"][3] and "t = 1.00 s" in run.summary["reason"][3]
    assert run.manifest.rig.faults == [
        {"device": "loadcell", "fault": "status_fault", "at_s": 1.0, "trials": [3]}
    ]


@pytest.mark.subprocess
def test_dask_on_an_existing_scheduler(run_files, serial_run, tmp_path) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        scheduler_kwargs={"dashboard_address": ":0"},
    ) as cluster:
        run = run_loaded(
            load_protocol_text(SWEEP),
            RigFile(),
            "<built-in sim>",
            tmp_path / "run",
            options=RunOptions(seed=7, executor="dask", scheduler=cluster.scheduler_address),
        )
    assert run.status == "completed"
    assert run_files(tmp_path / "run") == run_files(serial_run)


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path) -> None:
    pytest.importorskip("distributed")
    with pytest.raises(ConfigError, match="--executor dask: cannot connect to tcp://127.0.0.1:9"):
        run_loaded(
            load_protocol_text(SWEEP),
            RigFile(),
            "<built-in sim>",
            tmp_path / "run",
            options=RunOptions(executor="dask", scheduler="tcp://127.0.0.1:9"),
        )
    assert not (tmp_path / "run").exists()  # refused before anything was written


@pytest.mark.subprocess
def test_run_protocol_takes_workers(run_files, serial_run, tmp_path) -> None:
    from softgrip_lab import run_protocol

    path = tmp_path / "short_sweep.yaml"
    path.write_text(SWEEP)
    run = run_protocol(path, out=tmp_path / "run", seed=7, workers=2)
    assert run.manifest.executor == ExecutorRecord(kind="local", workers=2)
    assert run_files(tmp_path / "run") == run_files(serial_run)


# -- the parent dies or is interrupted: no worker outlives it, no traceback --------------------

PARALLEL_LONG = long_trials([1, 3600, 1, 3600])  # trials 1 and 3 run for 8 h (simulated)
# a thread running when the workers start: they come from the fork server instead of a fork
WITH_A_THREAD = (
    "import sys, threading, time; sys.argv[0] = 'sglab'; "
    "threading.Thread(target=time.sleep, args=(1e6,), daemon=True).start(); "
    "from softgrip_lab.cli import main; main()"
)


def _long_run(folder: Path) -> list[str]:
    (folder / "long.yaml").write_text(PARALLEL_LONG)
    (folder / "patient.yaml").write_text(PATIENT_RIG)
    return [
        "run",
        "long.yaml",
        "--rig",
        "patient.yaml",
        "--out",
        str(folder / "run"),
        "--workers",
        "2",
        "-q",
        "--no-report",
    ]


def _wait_for(check, what: str, seconds: float = 120) -> None:
    """Poll ``check()`` until true; a generous bound, for a loaded machine."""
    deadline = time.monotonic() + seconds
    while not check():
        assert time.monotonic() < deadline, f"{what} not within {seconds} s"
        time.sleep(0.05)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("start", ["fork", "forkserver"])
@pytest.mark.subprocess
def test_no_worker_outlives_a_killed_parent(tmp_path, sglab_argv, start) -> None:
    out = tmp_path / "run"
    argv = sglab_argv if start == "fork" else [sys.executable, "-c", WITH_A_THREAD]
    proc = subprocess.Popen(
        [*argv, *_long_run(tmp_path)],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        stdin=subprocess.DEVNULL,
    )
    try:
        _wait_for(lambda: (out / "trials" / "001" / "samples.csv").is_file(), "trial 1's start")
        workers = descendants(proc.pid)
        assert len(workers) >= 2
        proc.kill()
        # what `out=$(sglab run ...)` waits for: every holder of its stdout gone
        assert proc.communicate(timeout=120)[0] == b""
        _wait_for(lambda: not any(running(p) for p in workers), "the workers' exit")
    finally:
        proc.kill()
        proc.wait()
    end = [
        json.loads(line)
        for line in (out / "trials" / "001" / "events.jsonl").read_text().splitlines()
    ][-1]
    assert end["event"] == "trial_end" and end["status"] == "aborted"  # the worker vented first


@pytest.mark.subprocess
def test_ctrl_c_with_workers_ends_every_trial_without_a_traceback(tmp_path) -> None:
    out = tmp_path / "run"
    # Ctrl-C as a terminal sends it (to the process group) when trial 2 is handed out: trial 0
    # has ended, trial 1 is running in the other worker
    argv = [
        sys.executable,
        "-c",
        "from softgrip_lab.testing.signals import main; main()",
        "trial",
        "SIGINT",
        "3",
        "--group",
        "--",
        *_long_run(tmp_path),
    ]
    started = time.monotonic()
    proc = subprocess.run(
        argv,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        stdin=subprocess.DEVNULL,
        check=False,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert time.monotonic() - started < 120  # generous: bench/interrupt_workers.py has the figure
    assert proc.returncode == 130, proc.stderr
    assert "Traceback" not in proc.stderr and "Process ForkProcess" not in proc.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "aborted" and manifest["signal"] == "SIGINT"
    for trial in (out / "trials").iterdir():
        end = json.loads((trial / "events.jsonl").read_text().splitlines()[-1])
        assert end["event"] == "trial_end", trial
    end = json.loads((out / "trials" / "001" / "events.jsonl").read_text().splitlines()[-1])
    assert end["status"] == "aborted" and "interrupted" in end["reason"]


class BlockTrialOne:
    """An observer that puts a file where trial 1's folder goes, as a full or broken disk
    would refuse it: the worker's OSError is the machine's fault, not the trial's."""

    def trial_started(self, tp) -> None:
        """Block trial 1's folder before its job is handed out."""
        if tp.index == 1:
            (self.run_dir / "trials").mkdir(exist_ok=True)
            (self.run_dir / "trials" / "001").write_text("in the way")

    def step_started(self, tp, label: str, t_s: float) -> None:
        """Not reported by workers."""

    def trial_finished(self, tp, outcome, done: int) -> None:
        """Nothing."""


@pytest.mark.subprocess
def test_a_worker_s_os_error_is_an_infrastructure_failure_a_bug_is_not(tmp_path) -> None:
    from softgrip_lab.run.execute import infrastructure_error, is_infrastructure

    observer = BlockTrialOne()
    observer.run_dir = tmp_path / "run"
    run = run_loaded(
        load_protocol_text(SWEEP),
        RigFile(),
        "<built-in sim>",
        tmp_path / "run",
        options=RunOptions(workers=2, observer=observer),
    )
    reasons = dict(zip(run.summary["trial"], run.summary["reason"].fillna("")))
    assert reasons[1].startswith("infrastructure failure: worker error: FileExistsError")
    assert is_infrastructure(reasons[1]) and not any(is_infrastructure(reasons[i]) for i in (0, 2))
    assert infrastructure_error(OSError(28, "No space left on device"))
    assert not infrastructure_error(ValueError("a bug in a measure"))
