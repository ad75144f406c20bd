"""The run directory's lock: one writer at a time, claimed at creation, dropped when its holder
dies. The races are made certain with synchronised processes (a barrier, events), not sleeps."""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
from pathlib import Path

import pytest

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.data import writer
from softgrip_lab.data.runlock import LOCK_NAME, RunLock, lock_holder

FORK = mp.get_context("fork")
TIMEOUT_S = 60  # only a deadlock would wait this long


def _claim_after_the_check(out: str, barrier, results) -> None:  # noqa: ANN001 - mp objects
    """Claim ``out`` as a run folder, with both processes past the emptiness check first."""
    check = writer._is_empty

    def widened(folder: Path) -> bool:
        empty = check(folder)
        barrier.wait(TIMEOUT_S)  # the other process has checked too: the window is wide open
        return empty

    writer._is_empty = widened
    try:
        lock = writer.claim_run_dir(Path(out), "p")
    except ConfigError as exc:
        results.put(("refused", str(exc)))
        return
    results.put(("claimed", str(lock.dir)))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_two_runs_into_one_out_both_past_the_check_only_one_claims_it(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    barrier, results = FORK.Barrier(2), FORK.Queue()
    procs = [
        FORK.Process(target=_claim_after_the_check, args=(str(out), barrier, results))
        for _ in range(2)
    ]
    for p in procs:
        p.start()
    outcomes = sorted(results.get(timeout=TIMEOUT_S) for _ in procs)
    for p in procs:
        p.join(TIMEOUT_S)
    assert [o[0] for o in outcomes] == ["claimed", "refused"]
    assert outcomes[1][1] == f"output folder {out} is not empty; choose another --out"
    assert [p.name for p in out.iterdir()] == [LOCK_NAME]


def _hold(run: str, locked, done) -> None:  # noqa: ANN001 - mp events
    """Lock ``run``, say so, and hold it until told (or killed)."""
    lock = RunLock.acquire(run)
    locked.set()
    done.wait(TIMEOUT_S)
    lock.release()


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_second_writer_is_refused_naming_the_first_and_kill_9_frees_the_lock(
    tmp_path: Path,
) -> None:
    locked, done = FORK.Event(), FORK.Event()
    holder = FORK.Process(target=_hold, args=(str(tmp_path), locked, done))
    holder.start()
    try:
        assert locked.wait(TIMEOUT_S)
        assert lock_holder(tmp_path) == str(holder.pid)
        with pytest.raises(ConfigError) as info:
            RunLock.acquire(tmp_path)
        assert str(info.value).startswith(
            f"run directory {tmp_path} is in use by process {holder.pid}"
        )
    finally:
        os.kill(holder.pid, signal.SIGKILL)  # no release: the kernel drops the lock
        holder.join(TIMEOUT_S)
    assert lock_holder(tmp_path) is None
    lock = RunLock.acquire(tmp_path)  # the stale pid in the file does not matter
    assert (tmp_path / LOCK_NAME).read_text() == f"{os.getpid()}\n"
    lock.release()


def test_release_frees_the_lock_and_the_reserve(tmp_path: Path) -> None:
    lock = RunLock.create(tmp_path)
    lock.reserve()
    assert (tmp_path / ".sglab.reserve").stat().st_size == 256 * 1024
    lock.release()
    lock.release()  # twice is fine
    assert not (tmp_path / ".sglab.reserve").exists() and lock_holder(tmp_path) is None
    with pytest.raises(FileExistsError):  # a claimed folder stays claimed
        RunLock.create(tmp_path)
