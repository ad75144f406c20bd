"""The twin re-running the recorded trials at given parameter values, in batches handed to the
run package's executors (this process, ``--workers N`` processes, or Dask), as a sweep does.

Each trial runs with the seed it had in its run (from the run's seed and its index), so the
twin's noise and per-trial draws are the same at every parameter value: the simulated measures
are deterministic functions of the parameters, and finite differences of them are meaningful.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path

import numpy as np

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.fit.params import FitParameter, with_values
from softgrip_lab.fit.recorded import RecordedRun
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.execute import TrialJob, TrialResult
from softgrip_lab.run.rehearsal import twin_of
from softgrip_lab.trial.spec import TrialResolver

RunJobs = Callable[[Iterable[TrialJob]], Iterator[TrialResult]]
"""An executor's ``run``: trial jobs in, their results out as they finish."""


def fit_twin(rig: RigFile) -> RigFile:
    """The rig as the fit's twin: every device simulated, simulated time, no injected faults
    (a fault would make the measures jump with the trial, not with the parameters)."""
    return twin_of(rig).model_copy(update={"faults": []})


class TwinRuns:
    """Simulates every recorded trial of every run at parameter vectors; counts the trials."""

    def __init__(
        self,
        runs: Sequence[RecordedRun],
        params: Sequence[FitParameter],
        twin: RigFile,
        run_jobs: Callable[[], RunJobs],
        scratch: Path,
    ) -> None:
        self.runs, self.params, self.twin = list(runs), list(params), twin
        self.run_jobs, self.scratch = run_jobs, scratch
        self.trials_run = 0
        self._batches = 0

    def simulate(self, xs: Sequence[np.ndarray]) -> list[list[np.ndarray]]:
        """Per parameter vector, per run, the simulated (trial, measure) values (NaN where a
        trial did not complete or a measure has no value)."""
        folder = Path(tempfile.mkdtemp(prefix=f"batch{self._batches}-", dir=self.scratch))
        self._batches += 1
        jobs, where = self._jobs(xs, folder)
        try:
            results = {r.index: r for r in self.run_jobs()(jobs)}
        finally:
            shutil.rmtree(folder, ignore_errors=True)
        self.trials_run += len(jobs)
        out = [[np.full(run.values.shape, math.nan) for run in self.runs] for _ in xs]
        for index, (k, r, t) in enumerate(where):
            result = results.get(index)
            if result is not None and result.outcome.status == "completed":
                out[k][r][t] = [_number(result.row.get(m)) for m in self.runs[r].measures]
        return out

    def _jobs(
        self, xs: Sequence[np.ndarray], folder: Path
    ) -> tuple[list[TrialJob], list[tuple[int, int, int]]]:
        """One job per (vector, run, trial), numbered through the batch so that each has its
        own folder; the trial keeps the seed of its index in its run."""
        jobs: list[TrialJob] = []
        where: list[tuple[int, int, int]] = []
        for k, x in enumerate(xs):
            rig = self.twin.model_copy(update={"sim": with_values(self.twin.sim, self.params, x)})
            for r, run in enumerate(self.runs):
                resolve = TrialResolver(run.loaded, rig, run.seed)
                for t, tp in enumerate(run.trials):
                    spec = resolve(tp)
                    point = dataclasses.replace(tp, index=len(jobs))
                    jobs.append(TrialJob(dataclasses.replace(spec, point=point), str(folder)))
                    where.append((k, r, t))
        return jobs, where


def _number(value: object) -> float:
    """A summary-row value as a float (NaN for an empty cell)."""
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


def check_completes(runs: TwinRuns, simulated: list[np.ndarray], x: np.ndarray) -> None:
    """A ConfigError when the twin at ``x`` leaves a recorded value without a simulated one."""
    lost = [
        f"{run.dir} trial {run.trials[t].index}"
        for run, sim in zip(runs.runs, simulated)
        for t in range(len(run.trials))
        if np.any(np.isnan(sim[t]) & ~np.isnan(run.values[t]))
    ]
    if lost:
        shown = ", ".join(f"{p.path} = {v:.6g}" for p, v in zip(runs.params, x))
        raise ConfigError(
            f"twin fit: the twin at {shown} gives no value where the run recorded one "
            f"({'; '.join(lost[:5])}{'; ...' if len(lost) > 5 else ''}): start from a rig "
            "whose twin completes these trials (--rig)"
        )
