"""One ``sglab twin fit``: read the runs, choose the twin to start from, fit, write the rig file
and its table; the executors are the run package's, one per batch of trials."""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.fit.outputs import fitted_rig_text, table_path, table_text, write_fitted_rig
from softgrip_lab.fit.params import parse_parameters
from softgrip_lab.fit.recorded import RecordedRun, read_recorded_run
from softgrip_lab.fit.simulate import RunJobs, TwinRuns, fit_twin
from softgrip_lab.fit.twin_fit import FitResult, fit
from softgrip_lab.rig.rigfile import RigFile, load_rig
from softgrip_lab.run.dask_executor import import_distributed, local_cluster
from softgrip_lab.run.runner import make_executor


@dataclass(frozen=True)
class FitOptions:
    """Where the twin's trials run: ``sglab run``'s --workers, --executor, --scheduler."""

    workers: int = 1
    executor: str = "local"
    scheduler: str | None = None
    max_evaluations: int = 40


@dataclass
class FitOutput:
    """A finished fit: its result, the rig file written and its table."""

    result: FitResult
    rig: Path
    table: Path


def base_rig(runs: Sequence[RecordedRun], rig: Path | None) -> tuple[RigFile, str | None]:
    """The rig the fit starts from: ``--rig``, else the rig file the first run recorded (if it
    is still there), else the built-in twin; and its path (None: the built-in twin)."""
    recorded = runs[0].rig_path
    if rig is None and recorded is not None and Path(recorded).is_file():
        rig = Path(recorded)
    if rig is None:
        return RigFile(), None
    return load_rig(rig)


@contextlib.contextmanager
def scheduler_for(options: FitOptions) -> Iterator[str | None]:
    """The Dask scheduler every batch of the fit connects to: ``--scheduler``, else (with
    ``--executor dask``) one LocalCluster of ``--workers`` processes for the whole fit, closed
    after it: a cluster per batch would spend seconds starting and stopping each."""
    if options.executor != "dask" or options.scheduler is not None:
        yield options.scheduler
        return
    with local_cluster(import_distributed(), options.workers) as cluster:
        yield cluster.scheduler_address


def fit_runs(
    run_dirs: Sequence[Path],
    names: Sequence[str],
    rig: Path | None,
    out: Path | None,
    options: FitOptions = FitOptions(),
) -> FitOutput:
    """Fit the named twin parameters to the runs; write the fitted rig file and its table."""
    params = parse_parameters(names)
    runs = [read_recorded_run(Path(d)) for d in run_dirs]
    base, base_path = base_rig(runs, rig)
    twin = fit_twin(base)
    out = out or Path(run_dirs[0]) / "fitted.yaml"
    if not out.parent.is_dir():
        raise ConfigError(f"--out {out}: no folder {out.parent} to write the fitted rig in")
    # the options checked (a worker count, a scheduler without dask) before any trial runs
    make_executor(options.workers, options.executor, options.scheduler, twin, None, None)
    x0 = np.array([p.get(twin.sim) for p in params])
    scratch = Path(tempfile.mkdtemp(prefix=".sglab-twin-fit-", dir=out.parent))
    try:
        with scheduler_for(options) as scheduler:

            def run_jobs() -> RunJobs:
                return make_executor(
                    options.workers, options.executor, scheduler, twin, None, None
                ).run

            result = fit(
                TwinRuns(runs, params, twin, run_jobs, scratch), x0, options.max_evaluations
            )
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    text = fitted_rig_text(base, base_path, result, " ".join(str(d) for d in run_dirs))
    write_fitted_rig(out, text)
    table = table_path(out)
    table.write_text(table_text(result, out), encoding="utf-8")
    return FitOutput(result, out, table)
