"""The notebook API: run a protocol file and, if asked, write its reports, in one call."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from softgrip_lab.run.runner import Run
from softgrip_lab.run.runner import run_protocol as _run_data
from softgrip_lab.trial.operator import Operator


def run_protocol(
    path: str | Path,
    rig: str | Path | None = None,
    out: str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
    seed: int = 0,
    report: bool = False,
    workers: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    operator: Operator | None = None,
) -> Run:
    """Validate and run a protocol file, as :func:`softgrip_lab.run.runner.run_protocol` does.

    ``report=True`` also writes stats.csv, fits.csv, figures/ and report.pdf, as ``sglab run``
    does; off by default so that loops over many runs in a notebook stay fast.
    """
    run = _run_data(path, rig, out, overrides, seed, workers, executor, scheduler, operator)
    if report:
        from softgrip_lab.report import write_reports

        write_reports(run.dir)
    return run
