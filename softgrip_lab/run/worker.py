"""The worker process of :class:`~softgrip_lab.run.pool.ProcessExecutor`: runs the trial
jobs its pipe brings and never outlives the run.

It ignores Ctrl-C and SIGHUP (they reach the whole process group: the run's process decides);
SIGTERM, from the run's process or from the kernel when that process dies (Linux
``PR_SET_PDEATHSIG``), ends its trial the way an interrupt does: vented, ``trial_end``, exit.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import weakref
from multiprocessing.connection import Connection
from typing import Any

from softgrip_lab.core.errors import DiskFull, RunInterrupted
from softgrip_lab.core.interrupts import interrupted
from softgrip_lab.rig.assembly import close_open_rigs
from softgrip_lab.run.execute import (
    TrialResult,
    execute_trial,
    full_disk,
    infrastructure_error,
    lost_trial,
)

#: A worker idle for this long checks that its parent is still alive (where the parent-death
#: signal is not available; on Linux the kernel tells it at once).
_PARENT_POLL_S = 1.0

_PR_SET_PDEATHSIG = 1  # linux/prctl.h

PARENT_ENDS: weakref.WeakSet[Connection] = weakref.WeakSet()
"""This process's ends of its workers' pipes: a forked worker closes its copies, so that its
pipe reports EOF when the parent dies."""


def worker_main(conn: Connection, parent: int | None) -> None:
    """A worker process: run the jobs sent over ``conn`` until told to stop (None), its parent
    dies, or SIGTERM (the parent's stop, or the parent's death) ends it after the trial vented."""
    for end in list(PARENT_ENDS):  # a fork's copies of the parent's ends
        end.close()
    # Ctrl-C (and a closed terminal) reach the whole process group: the parent alone decides.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _stop_worker)
    try:
        _serve(conn, _die_with_parent(parent))
    except RunInterrupted:  # the trial vented and wrote its trial_end on the way out
        close_open_rigs()


def _stop_worker(signum: int, frame: Any) -> None:
    """SIGTERM in a worker: end the trial the way an interrupt does (vent, trial_end), exit."""
    raise interrupted(signum)


def _die_with_parent(parent: int | None) -> int:
    """Ask the kernel for SIGTERM when the parent dies (Linux); the parent's pid."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    if parent is None:  # started by a fork server: that is the parent, and must die with ours
        _release_fork_server()
        return os.getppid()
    if os.getppid() != parent:  # the parent died before the request above
        raise RunInterrupted("the parent process is gone")
    return parent


def _release_fork_server() -> None:
    """Close this worker's copy of the fork server's "client alive" pipe end: while a worker
    holds it, the server outlives the run, and so (its children) do the workers."""
    from multiprocessing import forkserver

    server = forkserver._forkserver  # type: ignore[attr-defined]  # noqa: SLF001
    fd = getattr(server, "_forkserver_alive_fd", None)
    if fd is not None:
        with contextlib.suppress(OSError):
            os.close(fd)
        # a private CPython attribute (read with getattr above), absent from typeshed's ForkServer
        server._forkserver_alive_fd = None  # type: ignore[attr-defined]  # noqa: SLF001


def _serve(conn: Connection, parent: int) -> None:
    """Receive jobs and send back results while the parent lives."""
    while True:
        while not conn.poll(_PARENT_POLL_S):
            if os.getppid() != parent:
                return
        try:
            job = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            return
        if job is None:
            return
        result: TrialResult | DiskFull
        try:
            result = execute_trial(job)
        except Exception as exc:  # noqa: BLE001 - a bug in one trial must not end the sweep
            close_open_rigs()  # a trial that raised before its own cleanup: vent it here
            # a full disk fails every later trial too: the run's process stops the run
            result = full_disk(exc, job) or lost_trial(
                job, f"worker error: {type(exc).__name__}: {exc}", infra=infrastructure_error(exc)
            )
        try:
            conn.send(result)
        except OSError:  # the parent is gone (a broken pipe): nobody to tell
            return
