"""What a fit compares the twin with: each run's trials (protocol.yaml, the manifest's seed) and
their recorded measures (summary.csv), with each measure's spread."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.data.reader import load_run
from softgrip_lab.protocol.loader import LoadedProtocol, TrialPoint, load_protocol_text


@dataclass(frozen=True)
class Spread:
    """The scale a measure's residuals are divided by, and where it comes from."""

    value: float
    source: str
    """``repeats`` (pooled over the sweep points' repeats), ``trials`` (over all the trials:
    no point was repeated), ``magnitude`` (one value: its size) or ``unit`` (1)."""


@dataclass(frozen=True)
class RecordedRun:
    """One run as a fit sees it: its protocol, seed, completed trials and measures."""

    dir: Path
    loaded: LoadedProtocol
    seed: int
    trials: list[TrialPoint]
    """The completed trials with at least one recorded measure, by index."""
    measures: list[str]
    values: np.ndarray
    """Recorded value per (trial, measure), NaN where the run recorded none."""
    spreads: list[Spread]
    rig_path: str | None = None
    """The rig file the run recorded (the manifest's), or None for the built-in twin."""

    def label(self, m: int) -> str:
        """``RUN_DIR:measure`` of measure column ``m``."""
        return f"{self.dir}:{self.measures[m]}"


def read_recorded_run(run_dir: Path) -> RecordedRun:
    """Read a run directory for a fit; a ConfigError naming the file when it cannot serve."""
    run = load_run(run_dir)
    if run.protocol_text is None:
        raise ConfigError(f"{run_dir}: no protocol.yaml; the run's trials cannot be re-run")
    loaded = load_protocol_text(run.protocol_text, str(Path(run_dir) / "protocol.yaml"))
    measures = list(loaded.model.measures)
    if not measures:
        raise ConfigError(f"{run_dir}/protocol.yaml: the protocol has no measures to fit to")
    points = {tp.index: tp for tp in loaded.trials(run.manifest.seed)}
    trials, rows = _completed(Path(run_dir), run.summary, points, measures)
    values = np.array([[_number(r.get(m)) for m in measures] for r in rows], dtype=float)
    values = values.reshape(len(trials), len(measures))
    spreads = [_spread(values[:, j], [tp.point for tp in trials]) for j in range(len(measures))]
    rig = run.manifest.rig.path
    rig_path = None if rig in (None, "<built-in sim>") else rig
    return RecordedRun(
        Path(run_dir), loaded, run.manifest.seed, trials, measures, values, spreads, rig_path
    )


def _completed(
    run_dir: Path, summary: pd.DataFrame, points: dict[int, TrialPoint], measures: list[str]
) -> tuple[list[TrialPoint], list[dict[Any, Any]]]:
    """The completed trials with a recorded measure, each checked to be one of the protocol's."""
    where = run_dir / "summary.csv"
    missing = [c for c in ("trial", "status", *measures) if c not in summary.columns]
    if missing:
        raise ConfigError(f"{where}:1: no column {', '.join(missing)} (the protocol's measures)")
    trials, rows = [], []
    for line, row in enumerate(summary.to_dict("records"), start=2):
        if row["status"] != "completed" or all(math.isnan(_number(row[m])) for m in measures):
            continue
        index = row["trial"]
        if not isinstance(index, (int, np.integer)) or int(index) not in points:
            raise ConfigError(
                f"{where}:{line}: trial = {index!r} is not one of the protocol's trials "
                f"(0 to {len(points) - 1})"
            )
        trials.append(points[int(index)])
        rows.append(row)
    if not trials:
        raise ConfigError(f"{where}: no completed trial with a recorded measure to fit to")
    order = sorted(range(len(trials)), key=lambda i: trials[i].index)
    return [trials[i] for i in order], [rows[i] for i in order]


def _number(value: object) -> float:
    """A summary cell as a float (NaN when empty or not a number)."""
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


def _spread(column: np.ndarray, point_of: list[int]) -> Spread:
    """The pooled standard deviation of the repeats at each sweep point; without repeats the
    standard deviation over all trials, then the size of the one value, then 1."""
    ok = ~np.isnan(column)
    by_point: dict[int, list[float]] = {}
    for value, p, good in zip(column, point_of, ok):
        if good:
            by_point.setdefault(p, []).append(float(value))
    groups = [np.array(v) for v in by_point.values() if len(v) > 1]
    dof = sum(len(g) - 1 for g in groups)
    if dof > 0:
        pooled = math.sqrt(sum(float(((g - g.mean()) ** 2).sum()) for g in groups) / dof)
        if pooled > 0:
            return Spread(pooled, "repeats")
    good = column[ok]
    if len(good) > 1 and float(np.std(good, ddof=1)) > 0:
        return Spread(float(np.std(good, ddof=1)), "trials")
    size = float(np.sqrt(np.mean(good**2))) if len(good) else 0.0
    return Spread(size, "magnitude") if size > 0 else Spread(1.0, "unit")
