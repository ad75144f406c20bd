"""Trials on a Dask distributed cluster (the optional ``[dask]`` extra).

Every worker writes its trials into the run directory itself, so the run directory must be on a
file system all workers share (the local disk for a ``LocalCluster``, NFS or similar for a real
cluster). Without a scheduler address a ``LocalCluster`` of ``workers`` single-threaded
processes is started for the run and closed after it.
"""

from __future__ import annotations

import contextlib
import logging
import signal
from collections.abc import Iterable, Iterator
from typing import Any

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.core.extras import optional_module
from softgrip_lab.run.execute import (
    TrialJob,
    TrialResult,
    execute_trial,
    full_disk,
    infrastructure_error,
    lost_trial,
)

#: Trials submitted ahead of the finished ones per worker: enough to keep workers busy without
#: holding a 100,000-trial sweep's futures at once.
_AHEAD_PER_WORKER = 4


def import_distributed() -> Any:
    """Dask distributed, or a ConfigError that names the ``[dask]`` extra."""
    return optional_module(
        "distributed", "--executor dask needs Dask distributed: pip install 'softgrip-lab[dask]'"
    )


def local_cluster(distributed: Any, workers: int) -> Any:
    """A LocalCluster of ``workers`` single-threaded processes, for trials."""
    return distributed.LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        # no dashboard, and its health server on a free port: 8787 may be another cluster's
        scheduler_kwargs={"dashboard_address": ":0"},
        # a lost task comes back as its trial's reason; the workers' own warnings at shutdown
        # (cancelled tasks, a closed scheduler) are no news to the user
        silence_logs=logging.CRITICAL,
    )


def _parent_decides(distributed: Any) -> Any:
    """A worker plugin: a LocalCluster's workers ignore Ctrl-C and SIGHUP, which a terminal
    sends to the whole process group; the run's process alone decides (and stops them)."""

    class ParentDecides(distributed.WorkerPlugin):  # type: ignore[misc,name-defined]
        name = "sglab-parent-decides"

        def setup(self, worker: Any) -> None:
            with contextlib.suppress(ValueError):  # not the worker's main thread: nothing to do
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                signal.signal(signal.SIGHUP, signal.SIG_IGN)

    return ParentDecides()


class DaskExecutor:
    """Runs trials as Dask tasks on an existing scheduler or a LocalCluster."""

    def __init__(self, workers: int, scheduler: str | None = None) -> None:
        self.workers, self.scheduler = workers, scheduler
        self._client: Any = None
        self._cluster: Any = None

    def start(self) -> None:
        """Connect to the scheduler (or start the LocalCluster) before anything is written."""
        if self._client is None:
            self._client, self._cluster = self._connect(import_distributed())

    def close(self) -> None:
        """Close the client, and the LocalCluster if this executor started it."""
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        self._client = self._cluster = None

    def _connect(self, distributed: Any) -> tuple[Any, Any]:
        """A client of the given scheduler, else of a new LocalCluster (also returned)."""
        try:
            if self.scheduler:
                return distributed.Client(self.scheduler, timeout="10s"), None
            cluster = local_cluster(distributed, self.workers)
            client = distributed.Client(cluster)
            client.register_plugin(_parent_decides(distributed))
            return client, cluster
        except (OSError, TimeoutError) as exc:
            where = self.scheduler or "a LocalCluster"
            raise ConfigError(f"--executor dask: cannot connect to {where}: {exc}") from exc

    def run(self, jobs: Iterable[TrialJob]) -> Iterator[TrialResult]:
        """Submit a bounded number of trials ahead; yield results as they complete."""
        self.start()
        distributed, client = import_distributed(), self._client
        pending = iter(jobs)
        ahead = _AHEAD_PER_WORKER * max(1, len(client.scheduler_info()["workers"]))
        futures = distributed.as_completed()
        jobs_of: dict[str, TrialJob] = {}
        try:
            for _ in range(ahead):
                self._submit(client, futures, pending, jobs_of)
            for future in futures:
                result = self._result(future, jobs_of.pop(future.key))
                yield result  # first: on_failure: stop may end the job stream
                self._submit(client, futures, pending, jobs_of)
        finally:
            self.close()

    @staticmethod
    def _submit(
        client: Any, futures: Any, pending: Iterator[TrialJob], jobs_of: dict[str, TrialJob]
    ) -> None:
        job = next(pending, None)
        if job is None:
            return
        # pure=False: two trials with equal jobs (there are none, but) must both run
        future = client.submit(execute_trial, job, pure=False, retries=0)
        jobs_of[future.key] = job
        futures.add(future)

    @staticmethod
    def _result(future: Any, job: TrialJob) -> TrialResult:
        """The trial's result, or a failed trial carrying the task's error (a dead worker)."""
        try:
            return future.result()
        except Exception as exc:  # noqa: BLE001 - KilledWorker, a worker's exception, ...
            full = full_disk(exc, job)
            if full is not None:  # no later trial has room either: the run stops
                raise full from exc
            return lost_trial(
                job,
                f"dask task failed: {type(exc).__name__}: {exc}",
                infra=infrastructure_error(exc),
            )
