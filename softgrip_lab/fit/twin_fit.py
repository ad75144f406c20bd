"""``sglab twin fit``: adjust named twin parameters so that the twin, re-running each recorded
trial with its seed, gives the recorded measures (weighted least squares, bounded by the
parameters' declarations), or say which parameters the data cannot determine.

The residual of a recorded value is (simulated - recorded) / spread, the spread being the
measure's own scatter over repeats (:mod:`softgrip_lab.fit.recorded`): a measure in N and one in
mm weigh by how well the data know them. The Jacobian is a forward difference with a step of
:data:`REL_STEP` of each parameter: the simulated measures are exact functions of the parameters
(fixed seeds), but they are sampled at the rig's ticks and written to 6 decimals, so a step far
below a percent would see the rounding and the tick grid, not the slope; a percent is far below
the accuracy a fit is asked for (5 %) and the measures are close to linear over it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from softgrip_lab.core.errors import NotIdentifiable
from softgrip_lab.fit.params import FitParameter
from softgrip_lab.fit.recorded import RecordedRun
from softgrip_lab.fit.simulate import TwinRuns, check_completes

REL_STEP = 0.01
"""Finite-difference step, relative to the parameter's size (see the module docstring)."""

MIN_SINGULAR = 1e-3
"""Smallest singular value, relative to the largest, of the Jacobian with each parameter's
column normalised, below which the data determine only a combination of the parameters (two
columns more than 99.9999 % alike)."""

MAX_REL_SD = 1.0
"""Largest uncertainty (1 sd), relative to the fitted value, of a parameter the data determine:
beyond it the data do not even fix the value's size."""


@dataclass
class MeasureFit:
    """One run's measure before and after the fit, in the measure's own unit."""

    run: str
    measure: str
    n: int
    spread: float
    spread_source: str
    rms_before: float
    rms_after: float
    mean_after: float
    """Mean signed residual (simulated - recorded) after the fit."""


@dataclass
class FitResult:
    """The fitted parameters, their uncertainties, and every measure's residuals."""

    params: list[FitParameter]
    before: np.ndarray
    after: np.ndarray
    sd: np.ndarray
    """One standard deviation of each fitted value (from the Jacobian at the optimum)."""
    measures: list[MeasureFit] = field(default_factory=list)
    trials_run: int = 0
    evaluations: int = 0
    message: str = ""


class Objective:
    """The weighted residuals at a parameter vector and their forward-difference Jacobian,
    each Jacobian's trials run as one batch; the last point's residuals are kept for it."""

    def __init__(self, twin: TwinRuns, x0: np.ndarray) -> None:
        self.twin, self.x0 = twin, x0
        runs = twin.runs
        self.mask = [~np.isnan(r.values) for r in runs]
        self.recorded = np.concatenate([r.values[m] for r, m in zip(runs, self.mask)])
        self.spread = np.concatenate(
            [
                np.broadcast_to([s.value for s in r.spreads], r.values.shape)[m]
                for r, m in zip(runs, self.mask)
            ]
        )
        self.evaluations = 0
        self._last: tuple[bytes, np.ndarray] | None = None

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """(simulated - recorded) / spread of every recorded value at ``x``."""
        if self._last is not None and self._last[0] == x.tobytes():
            return self._last[1]
        return self._batch([x])[0]

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """d residual / d parameter at ``x``, by forward differences (one batch of trials)."""
        base, steps = self.residuals(x), self.steps(x)
        shifted = [x + np.eye(len(x))[j] * h for j, h in enumerate(steps)]
        cols = self._batch(shifted)
        return np.column_stack([(c - base) / h for c, h in zip(cols, steps)])

    def steps(self, x: np.ndarray) -> np.ndarray:
        """Each parameter's step: REL_STEP of its size, toward the inside of its bounds."""
        out = []
        for p, v, v0 in zip(self.twin.params, x, self.x0):
            size = max(abs(v), abs(v0)) or min(1.0, p.upper - p.lower)
            h = REL_STEP * size
            out.append(-h if v + h > p.upper else h)
        return np.array(out)

    def _batch(self, xs: Sequence[np.ndarray]) -> list[np.ndarray]:
        simulated = self.twin.simulate(xs)
        out = []
        for x, per_run in zip(xs, simulated):
            check_completes(self.twin, per_run, x)
            sim = np.concatenate([s[m] for s, m in zip(per_run, self.mask)])
            out.append((sim - self.recorded) / self.spread)
        self.evaluations += len(xs)
        self._last = (xs[-1].tobytes(), out[-1]) if len(xs) == 1 else self._last
        return out


def fit(twin: TwinRuns, x0: np.ndarray, max_evaluations: int = 40) -> FitResult:
    """Fit the parameters from ``x0``; NotIdentifiable, before the fit when the data at ``x0``
    cannot determine them, or after it at the optimum."""
    objective = Objective(twin, x0)
    r0 = objective.residuals(x0)
    j0 = objective.jacobian(x0)
    require_identifiable(j0, twin, x0, objective.steps(x0), "at the starting values")
    lower = np.array([p.lower for p in twin.params])
    upper = np.array([p.upper for p in twin.params])
    solution = least_squares(
        objective.residuals,
        np.clip(x0, lower, upper),
        jac=lambda x: j0 if np.array_equal(x, x0) else objective.jacobian(x),
        bounds=(lower, upper),
        x_scale=np.abs(objective.steps(x0)) / REL_STEP,
        method="trf",
        xtol=1e-6,
        ftol=1e-8,
        max_nfev=max_evaluations,
    )
    x, jac = solution.x, np.asarray(solution.jac)
    require_identifiable(jac, twin, x, objective.steps(x), "at the fitted values")
    sd = np.sqrt(np.diag(np.linalg.pinv(jac.T @ jac)))
    require_determined(twin, x, sd)
    result = FitResult(list(twin.params), x0, x, sd, message=str(solution.message))
    result.measures = measure_fits(twin.runs, objective, r0, objective.residuals(x))
    result.trials_run, result.evaluations = twin.trials_run, objective.evaluations
    return result


def measure_fits(
    runs: Sequence[RecordedRun], objective: Objective, before: np.ndarray, after: np.ndarray
) -> list[MeasureFit]:
    """Each run's measure: its spread and its residuals' RMS before and after, in its unit."""
    out, start = [], 0
    for run, mask in zip(runs, objective.mask):
        n = int(mask.sum())
        cols = np.nonzero(mask)[1]
        b, a = before[start : start + n], after[start : start + n]
        for m, name in enumerate(run.measures):
            pick = cols == m
            if not pick.any():
                continue
            s = run.spreads[m]
            out.append(
                MeasureFit(
                    str(run.dir),
                    name,
                    int(pick.sum()),
                    s.value,
                    s.source,
                    float(np.sqrt(np.mean(b[pick] ** 2))) * s.value,
                    float(np.sqrt(np.mean(a[pick] ** 2))) * s.value,
                    float(np.mean(a[pick])) * s.value,
                )
            )
        start += n
    return out


def require_identifiable(
    jac: np.ndarray, twin: TwinRuns, x: np.ndarray, steps: np.ndarray, when: str
) -> None:
    """NotIdentifiable naming the parameters the data cannot determine (no measure changes
    with them, or only a combination of them changes the measures), with the runs used."""
    problems = undetermined(jac, [p.path for p in twin.params], steps)
    if problems:
        runs = " ".join(str(r.dir) for r in twin.runs)
        raise NotIdentifiable(
            f"twin fit {runs}: these runs cannot determine the parameters ({when}): "
            f"{'; '.join(problems)}. Add runs whose measures depend on them, or fit fewer "
            "parameters (--params)"
        )


def require_determined(twin: TwinRuns, x: np.ndarray, sd: np.ndarray) -> None:
    """NotIdentifiable naming each parameter whose uncertainty exceeds MAX_REL_SD of its value."""
    loose = [
        f"{p.path} = {v:.4g} +/- {e:.2g}{'' if p.unit == '1' else ' ' + p.unit}: the "
        "uncertainty is larger than the value"
        for p, v, e in zip(twin.params, x, sd)
        if not e <= MAX_REL_SD * abs(v)
    ]
    if loose:
        runs = " ".join(str(r.dir) for r in twin.runs)
        raise NotIdentifiable(
            f"twin fit {runs}: these runs cannot determine the parameters (at the fitted "
            f"values): {'; '.join(loose)}. Add runs (more sweep points, repeats) whose measures "
            "depend on them, or fit fewer parameters (--params)"
        )


def undetermined(jac: np.ndarray, names: Sequence[str], steps: np.ndarray) -> list[str]:
    """What the Jacobian (residuals per unit of each parameter) cannot determine, in words."""
    m, n = jac.shape
    if m < n:
        return [f"{m} recorded value(s) for {n} parameters ({', '.join(names)})"]
    effect = np.abs(jac * steps).max(axis=0)  # the largest residual change one step made
    flat = [names[j] for j in range(n) if effect[j] == 0.0]
    problems = [
        f"{name}: no recorded measure changes with it (a {REL_STEP:.0%} step changed none)"
        for name in flat
    ]
    live = [j for j in range(n) if effect[j] > 0.0]
    if len(live) < 2:
        return problems
    cols = jac[:, live] / np.linalg.norm(jac[:, live], axis=0)
    _, sv, vt = np.linalg.svd(cols, full_matrices=False)
    for k in np.nonzero(sv < MIN_SINGULAR * sv[0])[0]:
        tied = [names[live[i]] for i in np.nonzero(np.abs(vt[k]) > 0.1)[0]]
        problems.append(
            f"{' and '.join(tied)} change the measures alike: the data determine only a "
            f"combination of them (singular value {sv[k] / sv[0]:.1e} of the largest)"
        )
    return problems
