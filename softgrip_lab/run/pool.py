"""Executors: where trials run. In this process, in worker processes, or on a Dask cluster.

Each executor takes trial jobs and yields their results as the trials finish. A worker that
dies (segfault, ``kill -9``, out of memory) costs only its own trial, which comes back failed
with the reason; a fresh worker takes its place and the others go on. A full disk is not one
trial's failure: the worker sends back the :class:`~softgrip_lab.core.errors.DiskFull`, which ends
the run as it does in one process. A worker never outlives
the run: it ignores Ctrl-C (the run's process decides), ends its trial the way an interrupt
does (vented, ``trial_end``) on SIGTERM, which the kernel also sends when the run dies.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from multiprocessing.connection import wait
from multiprocessing.process import BaseProcess
from typing import Any, Protocol

from softgrip_lab.core.errors import DiskFull
from softgrip_lab.core.interfaces import TrialSink
from softgrip_lab.data.writer import TrialWriter, trial_dir
from softgrip_lab.devices.driver_registry import drivers
from softgrip_lab.protocol.loader import TrialPoint
from softgrip_lab.rig.assembly import NO_HOOKS, RigHooks
from softgrip_lab.run.execute import TrialJob, TrialResult, execute_trial, lost_trial
from softgrip_lab.run.worker import PARENT_ENDS, worker_main
from softgrip_lab.trial.loop import Operator

#: A worker that dies before it starts a trial (it never made the trial's folder) hands the
#: trial to a fresh worker, up to this many times.
_MAX_RETRIES = 2


class Executor(Protocol):
    """Runs trial jobs; yields each result as its trial finishes."""

    workers: int

    def start(self) -> None:
        """Get ready (start worker processes) while the run is still being checked."""
        ...

    def close(self) -> None:
        """Release what :meth:`start` took, if :meth:`run` did not."""
        ...

    def run(self, jobs: Iterable[TrialJob]) -> Iterator[TrialResult]:
        """Results in completion order; stop iterating to stop handing out trials."""
        ...


class _Worker:
    """One worker process with its pipe and the job it is running."""

    def __init__(self, ctx: Any) -> None:
        self.conn, child = ctx.Pipe()
        PARENT_ENDS.add(self.conn)
        parent = os.getpid() if ctx.get_start_method() == "fork" else None
        self.process: BaseProcess = ctx.Process(
            target=worker_main, args=(child, parent), daemon=True
        )
        self.process.start()
        child.close()
        self.job: TrialJob | None = None

    def give(self, job: TrialJob) -> None:
        self.job = job
        self.conn.send(job)

    def stop(self, now: bool = False) -> None:
        """Ask the process to end (SIGTERM: its trial vents and ends first) and reap it."""
        self.ask_to_stop(now)
        self.reap()

    def ask_to_stop(self, now: bool = False) -> None:
        """Tell the process to end after its job (None), or now (SIGTERM)."""
        try:
            if now:
                self.process.terminate()
            else:
                self.conn.send(None)
        except (OSError, ValueError):
            pass

    def reap(self) -> None:
        """Wait for the process to end (killed after 5 s) and close the pipe."""
        self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


def _context() -> Any:
    """fork when this process runs no other thread (workers start in milliseconds, with every
    module already imported); else forkserver (a fork must not copy another thread's locks);
    spawn where there is no fork."""
    if sys.platform.startswith("linux"):
        if threading.active_count() == 1:
            return mp.get_context("fork")
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["softgrip_lab.run.worker", "softgrip_lab.devices.builtin"])
        return ctx
    return mp.get_context("spawn")


class InlineExecutor:
    """Runs trials one after another in this process (the only choice on a hardware rig)."""

    workers = 1

    def __init__(
        self,
        operator: Operator | None = None,
        observe: Callable[[TrialPoint], Callable[[TrialWriter], TrialSink]] | None = None,
        hooks: RigHooks = NO_HOOKS,
    ) -> None:
        self.operator, self.observe, self.hooks = operator, observe, hooks

    def start(self) -> None:
        """Nothing to start."""

    def close(self) -> None:
        """Nothing to release."""

    def run(self, jobs: Iterable[TrialJob]) -> Iterator[TrialResult]:
        """Run each job here; exceptions (interrupts, vent failures) propagate."""
        for job in jobs:
            observe = self.observe(job.point) if self.observe else None
            yield execute_trial(job, self.operator, observe, self.hooks)


class ProcessExecutor:
    """Runs trials in ``workers`` processes of this machine."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._ctx = _context()
        self._pool: list[_Worker] = []
        self._started = False
        self._starter: threading.Thread | None = None
        self._retries: dict[int, int] = {}

    def start(self) -> None:
        """Start the worker processes: forked at once (milliseconds), or from the fork server
        in the background while the run is checked (its imports take ~0.5 s)."""
        if self._started:
            return
        self._started = True
        drivers()  # loaded once here, not by every worker in its first trial (cv2 takes seconds)
        if self._ctx.get_start_method() == "fork":
            # not from a second thread: the fork would copy locks the main thread holds meanwhile
            self._spawn()
        else:
            self._starter = threading.Thread(target=self._spawn, name="sglab-workers", daemon=True)
            self._starter.start()

    def _spawn(self) -> None:
        self._pool = [_Worker(self._ctx) for _ in range(self.workers)]

    def _wait_started(self) -> None:
        if self._starter is not None:
            self._starter.join()

    def close(self) -> None:
        """Stop the workers (those still running a trial at once)."""
        self._wait_started()
        for w in self._pool:  # all at once: each vents its trial while the others do
            w.ask_to_stop(now=w.job is not None)
        for w in self._pool:
            w.reap()
        self._pool = []

    def run(self, jobs: Iterable[TrialJob]) -> Iterator[TrialResult]:
        """Hand out jobs as workers become free; replace a worker that dies."""
        self.start()
        self._wait_started()
        pending, pool = iter(jobs), self._pool
        try:
            for i in range(len(pool)):
                self._feed(pool, i, pending)
            while any(w.job is not None for w in pool):
                yield from self._collect(pool, pending, self._ctx)
        finally:
            self.close()

    def _feed(self, pool: list[_Worker], i: int, pending: Iterator[TrialJob]) -> None:
        """Give worker ``i`` the next job; a worker that died while idle is replaced first."""
        job = next(pending, None)
        pool[i].job = None
        if job is None:
            return
        try:
            pool[i].give(job)
        except (OSError, ValueError):  # its pipe is closed: the process is gone
            pool[i].stop(now=True)
            pool[i] = _Worker(self._ctx)
            pool[i].give(job)

    def _after_death(self, dead: _Worker, fresh: _Worker, job: TrialJob) -> TrialResult | None:
        """A worker died with ``job``: a trial it never started goes to ``fresh`` (None); one it
        had started is lost, since a trial is never continued (its data so far stay)."""
        dead.process.join(timeout=1)
        code = dead.process.exitcode
        dead.stop(now=True)
        index = job.point.index
        started = trial_dir(job.run_dir, index).exists()
        self._retries[index] = self._retries.get(index, 0) + 1
        if not started and self._retries[index] <= _MAX_RETRIES:
            fresh.give(job)
            return None
        when = "during the trial" if started else f"before the trial, {_MAX_RETRIES + 1} times"
        return lost_trial(job, f"worker process died {when} (exit code {code})")

    def _collect(
        self, pool: list[_Worker], pending: Iterator[TrialJob], ctx: Any
    ) -> Iterator[TrialResult]:
        """Wait for any busy worker to answer or die; yield what came back."""
        busy = [w for w in pool if w.job is not None]
        ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy])
        for i, w in enumerate(pool):
            if w.job is None or (w.conn not in ready and w.process.sentinel not in ready):
                continue
            job = w.job
            try:
                result = w.conn.recv()
            except (EOFError, OSError):
                pool[i] = _Worker(ctx)
                result = self._after_death(w, pool[i], job)
                if result is None:
                    continue
            pool[i].job = None
            if isinstance(result, DiskFull):  # no later trial has room either: the run stops
                raise result
            yield result  # first: the runner may decide (on_failure: stop) that no more start
            self._feed(pool, i, pending)
