"""``expect:`` (one check per measure, per trial) and ``check:`` (what ``sglab check`` runs).

``expect: {F1_contact_bending_deg: {min: 20, max: 40}, ratio: {approx: 2.0, rel: 0.25}}``: a
completed trial whose measure is outside its bound (or empty) still keeps its data; summary.csv
names the measure in its ``expect_failed`` column, and ``sglab run`` exits 1.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from softgrip_lab.core.errors import Problem
from softgrip_lab.core.names import did_you_mean
from softgrip_lab.protocol.source import SourceDoc


class Expectation(BaseModel):
    """A band each trial's measure must lie in: min and/or max, or approx with rel and/or abs.

    The tolerance of ``approx`` is pytest.approx's: the larger of ``rel * |approx|`` and
    ``abs``. Bounds are included. An empty measure fails every expectation.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    min: float | None = Field(None, description="Lowest value allowed (included), measure's unit.")
    max: float | None = Field(None, description="Highest value allowed (included), measure's unit.")
    approx: float | None = Field(None, description="Expected value, measure's unit (with rel/abs).")
    rel: float | None = Field(
        None, ge=0, le=100, description="Relative tolerance of approx (0.25: within 25 %)."
    )
    abs: float | None = Field(
        None, ge=0, description="Absolute tolerance of approx, in the measure's unit."
    )

    @model_validator(mode="after")
    def _consistent(self) -> Expectation:
        banded = self.min is not None or self.max is not None
        tolerance = self.rel is not None or self.abs is not None
        if self.approx is not None and banded:
            raise ValueError("give min/max or approx (with rel/abs), not both")
        if self.approx is None and tolerance:
            raise ValueError("rel and abs are tolerances of approx: give approx too")
        if self.approx is not None and not tolerance:
            raise ValueError("approx needs a tolerance: rel (e.g. 0.1 for 10 %) and/or abs")
        if not banded and self.approx is None:
            raise ValueError("give min and/or max, or approx with rel and/or abs")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"min = {self.min:g} is above max = {self.max:g}")
        return self

    def interval(self) -> tuple[float, float]:
        """The values allowed, ``(lo, hi)`` inclusive (infinite where unbounded)."""
        if self.approx is None:
            lo = -math.inf if self.min is None else self.min
            return lo, math.inf if self.max is None else self.max
        tol = max(self.rel * abs(self.approx) if self.rel else 0.0, self.abs or 0.0)
        return self.approx - tol, self.approx + tol

    def holds(self, value: float) -> bool:
        """True when ``value`` lies in the band (never for NaN)."""
        lo, hi = self.interval()
        return not math.isnan(value) and lo <= value <= hi

    def describe(self) -> str:
        """The bound as written: ``min 20, max 40``, ``approx 2 (rel 0.25): 1.5..2.5``."""
        lo, hi = self.interval()
        if self.approx is None:
            given = [
                f"{k} {v:g}" for k, v in (("min", self.min), ("max", self.max)) if v is not None
            ]
            return ", ".join(given)
        tols = [f"{k} {v:g}" for k, v in (("rel", self.rel), ("abs", self.abs)) if v is not None]
        return f"approx {self.approx:g} ({', '.join(tols)}): {lo:g}..{hi:g}"


class CheckSection(BaseModel):
    """How much of the sweep ``sglab check`` runs on the twin."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    trials: Literal["all", "one_per_point"] = Field(
        "one_per_point",
        description="all: every trial of the sweep; one_per_point: one trial per sweep "
        "point (with its first vary: draw).",
    )


@dataclass(frozen=True)
class ExpectFailure:
    """One measure of one trial outside its expectation."""

    measure: str
    value: float
    bound: str

    def __str__(self) -> str:
        shown = "empty" if math.isnan(self.value) else f"{self.value:.6g}"
        return f"{self.measure} = {shown}, expected {self.bound}"


def expectation_failures(
    expect: Mapping[str, Expectation] | None, values: Mapping[str, float]
) -> list[ExpectFailure]:
    """The expectations ``values`` (a trial's measures) fail, in the order of ``expect:``."""
    out = []
    for name, band in (expect or {}).items():
        value = float(values.get(name, math.nan))
        if not band.holds(value):
            out.append(ExpectFailure(name, value, band.describe()))
    return out


def trial_failures(
    expect: Mapping[str, Expectation] | None, status: str, values: Mapping[str, float]
) -> list[ExpectFailure] | None:
    """What a trial's ``expect_failed`` holds: None without an ``expect:`` section, nothing
    for a trial that did not complete (its reason says why), else its failed expectations."""
    if expect is None:
        return None
    return expectation_failures(expect, values) if status == "completed" else []


def expect_problems(doc: SourceDoc) -> Iterator[Problem]:
    """``expect:`` entries naming no measure of the protocol, located at their key."""
    expect, measures = doc.data.get("expect"), doc.data.get("measures")
    if not isinstance(expect, dict):
        return
    names = list(measures) if isinstance(measures, dict) else []
    for name in expect:
        if name not in names:
            hint = did_you_mean(name, names) or (
                f"; the measures are: {', '.join(names)}" if names else "; there are no measures"
            )
            yield doc.problem(("expect", name), f"expect: no measure '{name}'{hint}", key=True)
