"""``sglab identify``: ARX models and contact thresholds from a run directory -> calibration.yaml.

Reads only what the run wrote: open-loop (``prbs``) ticks give each finger's ARX model, free
triangle tracking gives its threshold e_tr as a percentile of |e_t| (the paper's Sec. III).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from softgrip_lab.control.arx import ArxModel, fit_with_holdout
from softgrip_lab.core.errors import ConfigError
from softgrip_lab.core.names import FINGERS
from softgrip_lab.core.userfile import read_user_text
from softgrip_lab.data.atomic import write_text_atomic
from softgrip_lab.data.measures import MIN_IDENTIFY_SAMPLES, open_loop_data
from softgrip_lab.data.reader import load_run


@dataclass
class FingerIdentification:
    """What one finger's data gave: a model with its held-out fit, and/or a threshold."""

    model: ArxModel | None = None
    fit_pct: float | None = None
    n_samples: int = 0
    e_tr_deg: float | None = None
    n_errors: int = 0


@dataclass
class Identification:
    """Per-finger results of one run."""

    run_dir: Path
    fingers: dict[str, FingerIdentification] = field(default_factory=dict)


def _thresholds(run_dir: Path, percentile: float) -> dict[str, tuple[float, int]]:
    """e_tr per finger from the run's free triangle tracking, if it has any."""
    from softgrip_lab.report.stats import has_triangle, load_view, triangle_abs_errors

    view = load_view(run_dir)
    if not has_triangle(view):
        return {}
    errors = triangle_abs_errors(view)
    return {f: (float(np.percentile(e, percentile)), len(e)) for f, e in errors.items() if len(e)}


def identify_run(
    run_dir: Path, percentile: float = 80.0, holdout: float = 0.3, dead_zone: float | None = None
) -> Identification:
    """Identify every finger the run excited and every threshold it measured."""
    run = load_run(run_dir)
    rig = run.manifest.rig
    Ts = float(rig.Ts_s)
    dz = float(dead_zone if dead_zone is not None else rig.controller.d_bias_pct)
    out = Identification(Path(run_dir), {f: FingerIdentification() for f in FINGERS})
    samples = pd.concat([run.samples(i) for i in run.trial_indexes]) if run.trial_indexes else None
    for f in FINGERS:
        if samples is not None:
            u, y = open_loop_data(samples, f)
            if len(u) >= MIN_IDENTIFY_SAMPLES:
                out.fingers[f].model, out.fingers[f].fit_pct = fit_with_holdout(
                    u, y, dz, Ts, holdout
                )
                out.fingers[f].n_samples = len(u)
    for f, (e_tr, n) in _thresholds(Path(run_dir), percentile).items():
        out.fingers[f].e_tr_deg, out.fingers[f].n_errors = e_tr, n
    if not any(r.model or r.e_tr_deg for r in out.fingers.values()):
        raise ConfigError(
            f"{run_dir}: no open-loop (prbs) ticks and no triangle tracking to "
            "identify from; run protocols/calibration/identify.yaml or thresholds.yaml"
        )
    return out


def calibration_data(result: Identification, existing: dict[str, Any]) -> dict[str, Any]:
    """The calibration file's content: this run's results over what the file already had."""
    data = {
        "model": dict(existing.get("model") or {}),
        "fingers": dict(existing.get("fingers") or {}),
    }
    for f, r in result.fingers.items():
        if r.model is not None:
            data["model"][f] = {
                "a": [round(c, 8) for c in r.model.a],
                "b": [round(c, 8) for c in r.model.b],
                "dead_zone_pct": float(r.model.dead_zone_pct),
                "Ts_s": float(r.model.Ts_s),
                "fit_pct": round(float(r.fit_pct or 0.0), 3),
                "source": str(result.run_dir),
            }
        if r.e_tr_deg is not None:
            data["fingers"][f] = {"e_tr_deg": round(r.e_tr_deg, 4)}
    return data


def write_calibration(result: Identification, path: Path) -> None:
    """Merge the results into ``path`` (created if missing), atomically."""
    existing = yaml.safe_load(read_user_text(path, "calibration file")) if path.exists() else {}
    if existing is not None and not isinstance(existing, dict):
        raise ConfigError(
            f"{path}: not a calibration file (its top level is not a mapping); choose another --out"
        )
    header = (
        "# softgrip-lab calibration, written by `sglab identify`; use it from a rig file\n"
        "# with `calibration: <this file>` (relative to the rig file).\n"
    )
    body = yaml.safe_dump(calibration_data(result, existing or {}), sort_keys=False)
    write_text_atomic(path, header + body)
