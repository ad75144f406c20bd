"""The ``vary:`` section: twin and object parameters drawn from distributions, per trial.

Every trial's draws come from its own seed, ``(vary seed, sweep point, sample, parameter)``, so
any trial's values can be computed alone, in any order or process. A distribution may be
truncated with ``low``/``high``; a drawn value never leaves the limits of the field it sets
(validation refuses a distribution with more than :data:`TAIL` of its mass outside them, and
the rarer draws beyond are clipped).
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Collection, Iterator
from dataclasses import dataclass
from functools import lru_cache
from statistics import NormalDist
from typing import Annotated, Any, Literal, Self

import annotated_types as at
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from pydantic.fields import FieldInfo

from softgrip_lab.core.errors import Problem
from softgrip_lab.core.names import did_you_mean
from softgrip_lab.protocol.source import SourceDoc
from softgrip_lab.sim.params import SimFingerParams, SimParams

TAIL = 1e-6
"""Largest fraction of a distribution allowed beyond a field's limits (clipped when drawn)."""
_STD = NormalDist()
_VALUE = "the varied parameter's unit; with apply: scale, a factor (1)"
Apply = Literal["set", "add", "scale"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def _apply_field() -> Any:
    return Field(
        "set",
        description="set: the draw replaces the parameter; add: it is added to "
        "the rig's (or the protocol's) value; scale: it multiplies that value.",
    )


def _cut(side: str) -> Any:
    return Field(None, description=f"Truncate the distribution {side} ({_VALUE}).")


class _Dist(_Model):
    """What every distribution can do: its CDF, quantile, support, draws and mass."""

    def cdf(self, x: float) -> float:
        """P(X <= x) of the untruncated distribution."""
        raise NotImplementedError

    def ppf(self, p: float) -> float:
        """The quantile of the untruncated distribution at ``0 < p < 1``."""
        raise NotImplementedError

    def support(self) -> tuple[float, float]:
        """Where draws can land: the natural support cut by low/high."""
        raise NotImplementedError

    def mass(self, lo: float, hi: float) -> float:
        """Fraction of the (truncated) distribution within ``[lo, hi]``."""
        a, b = self.support()
        lo, hi = max(lo, a), min(hi, b)
        if hi <= lo:
            return 0.0
        return (self.cdf(hi) - self.cdf(lo)) / (self.cdf(b) - self.cdf(a))

    def draw(self, u: float) -> float:
        """The value at ``u`` in (0, 1), by inversion of the truncated CDF (no rejection)."""
        a, b = self.support()
        fa, fb = self.cdf(a), self.cdf(b)
        p = min(max(fa + u * (fb - fa), 1e-300), 1.0 - 2.0**-53)
        return min(max(self.ppf(p), a), b)

    @model_validator(mode="after")
    def _cut_ok(self) -> Self:
        """low below high, and the cut keeps enough of the distribution (every family)."""
        self._check_cut()
        return self

    def _check_cut(self) -> None:
        low, high = getattr(self, "low", None), getattr(self, "high", None)
        if low is not None and high is not None and low >= high:
            raise ValueError(f"low = {low:g} must be below high = {high:g}")
        a, b = self.support()
        if b <= a or self.cdf(b) - self.cdf(a) < TAIL:
            cut = ", ".join(
                f"{k} = {v:g}" for k, v in (("low", low), ("high", high)) if v is not None
            )
            raise ValueError(f"{cut} keep less than {TAIL:g} of {self}; widen the cut")


class Uniform(_Dist):
    """Every value in [low, high] equally likely."""

    dist: Literal["uniform"] = Field(description="Distribution family.")
    low: float = Field(description=f"Smallest value ({_VALUE}).")
    high: float = Field(description=f"Largest value ({_VALUE}).")
    apply: Apply = _apply_field()

    def cdf(self, x: float) -> float:
        """Linear from 0 at low to 1 at high."""
        return min(max((x - self.low) / (self.high - self.low), 0.0), 1.0)

    def ppf(self, p: float) -> float:
        """low + p (high - low)."""
        return self.low + p * (self.high - self.low)

    def support(self) -> tuple[float, float]:
        """[low, high]."""
        return self.low, self.high

    def __str__(self) -> str:
        return f"uniform({self.low:g}, {self.high:g})"


class Normal(_Dist):
    """Gaussian with mean and sd, optionally truncated to [low, high] (not clipped)."""

    dist: Literal["normal"] = Field(description="Distribution family.")
    mean: float = Field(description=f"Mean ({_VALUE}).")
    sd: float = Field(gt=0, description=f"Standard deviation ({_VALUE}).")
    low: float | None = _cut("below")
    high: float | None = _cut("above")
    apply: Apply = _apply_field()

    def cdf(self, x: float) -> float:
        """Phi((x - mean) / sd)."""
        return _STD.cdf((x - self.mean) / self.sd) if math.isfinite(x) else float(x > 0)

    def ppf(self, p: float) -> float:
        """mean + sd Phi^-1(p)."""
        return self.mean + self.sd * _STD.inv_cdf(p)

    def support(self) -> tuple[float, float]:
        """[low, high], unbounded where not given."""
        return (
            -math.inf if self.low is None else self.low,
            math.inf if self.high is None else self.high,
        )

    def __str__(self) -> str:
        return f"normal(mean {self.mean:g}, sd {self.sd:g})"


class LogNormal(_Dist):
    """exp of a Gaussian: median * exp(sigma Z); positive, optionally truncated to [low, high]."""

    dist: Literal["lognormal"] = Field(description="Distribution family.")
    median: float = Field(gt=0, description=f"Median ({_VALUE}).")
    sigma: float = Field(gt=0, le=5, description="Standard deviation of the log (1).")
    low: float | None = _cut("below")
    high: float | None = _cut("above")
    apply: Apply = _apply_field()

    def cdf(self, x: float) -> float:
        """Phi(ln(x / median) / sigma) for x > 0."""
        if x <= 0:
            return 0.0
        return _STD.cdf(math.log(x / self.median) / self.sigma) if math.isfinite(x) else 1.0

    def ppf(self, p: float) -> float:
        """median exp(sigma Phi^-1(p))."""
        return self.median * math.exp(self.sigma * _STD.inv_cdf(p))

    def support(self) -> tuple[float, float]:
        """[max(low, 0), high]."""
        return (
            0.0 if self.low is None else max(self.low, 0.0),
            math.inf if self.high is None else self.high,
        )

    def __str__(self) -> str:
        return f"lognormal(median {self.median:g}, sigma {self.sigma:g})"


Distribution = Annotated[Uniform | Normal | LogNormal, Field(discriminator="dist")]


def _uniform(seed: int, point: int, sample: int, name: str) -> float:
    """A uniform number in (0, 1) from its own seed sequence: no shared generator to advance."""
    key = [seed, point, sample, zlib.crc32(name.encode())]
    bits = int(np.random.SeedSequence(key).generate_state(1, np.uint64)[0]) >> 11
    return (bits + 0.5) * 2.0**-53


class Vary(_Model):
    """Twin and object parameters drawn per trial: ``samples`` draws at every sweep point."""

    samples: int = Field(
        ge=1,
        le=10_000,
        description="Draws per sweep point; each runs every "
        "repeat, so the trial count is points x samples x repeats.",
    )
    seed: int | None = Field(
        None, ge=0, le=2**63 - 1, description="Seed of the draws; none: the run's seed."
    )
    common_draws: bool = Field(
        True,
        description="true: sample k has the same draws at every sweep point (common "
        "random numbers: differences between points come from the sweep, not from different "
        "rigs); false: independent draws per point.",
    )
    parameters: dict[str, Distribution] = Field(
        max_length=64,
        description="Dotted path -> distribution: sim.<field>, "
        "sim.fingers.F1.<field>, sim.fingers.F2.<field> or object.<field>.",
    )

    @field_validator("parameters")
    @classmethod
    def _some(cls, value: dict[str, Any]) -> dict[str, Any]:
        if not value:
            raise ValueError("name at least one parameter to draw")
        return value

    def draw(self, point: int, sample: int, seed: int = 0) -> dict[str, float]:
        """The drawn values of one sample at one sweep point (``seed`` if no seed is given)."""
        s = self.seed if self.seed is not None else seed
        p = 0 if self.common_draws else point
        return {n: d.draw(_uniform(s, p, sample, n)) for n, d in self.parameters.items()}


# -- what can be varied ----------------------------------------------------------------------


@dataclass(frozen=True)
class Target:
    """A numeric field a ``vary:`` path names, with its unit and limits."""

    path: str
    keys: tuple[str, ...]
    unit: str
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False

    def clip(self, value: float) -> float:
        """``value`` moved inside the limits (open limits: the nearest float inside)."""
        lo = math.nextafter(self.low, math.inf) if self.low_open else self.low
        hi = math.nextafter(self.high, -math.inf) if self.high_open else self.high
        return min(max(value, lo), hi)


def _target(keys: tuple[str, ...], info: FieldInfo) -> Target:
    """The target for one model field, limits from its ge/gt/le/lt metadata."""
    extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
    t: dict[str, Any] = {"path": ".".join(keys), "keys": keys, "unit": str(extra.get("unit", "1"))}
    for m in info.metadata:
        if isinstance(m, (at.Ge, at.Gt)):
            t.update(
                low=float(getattr(m, "ge", getattr(m, "gt", 0))), low_open=isinstance(m, at.Gt)
            )
        elif isinstance(m, (at.Le, at.Lt)):
            t.update(
                high=float(getattr(m, "le", getattr(m, "lt", 0))), high_open=isinstance(m, at.Lt)
            )
    return Target(**t)


def _fields(numeric: bool) -> Iterator[tuple[tuple[str, ...], FieldInfo]]:
    """(keys, field) of every numeric (or every other) field of the twin and the object."""
    from softgrip_lab.protocol.models import ObjectSpec  # models imports this module

    models: list[tuple[type[BaseModel], tuple[str, ...]]] = [(SimParams, ("sim",))]
    models += [(SimFingerParams, ("sim", "fingers", f)) for f in ("F1", "F2")]
    models += [(ObjectSpec, ("object",))]
    for model, prefix in models:
        for name, info in model.model_fields.items():
            if (info.annotation in (float, int)) == numeric and name != "fingers":
                yield (*prefix, name), info


@lru_cache(maxsize=1)
def targets() -> dict[str, Target]:
    """Every path a ``vary:`` section may name."""
    return {".".join(keys): _target(keys, info) for keys, info in _fields(numeric=True)}


def find_target(path: str) -> Target:
    """The target named ``path``; ValueError with a suggestion when there is none."""
    found = targets().get(path)
    if found is not None:
        return found
    if path in {".".join(keys) for keys, _ in _fields(numeric=False)}:
        return _raise(f"'{path}' is not a number; vary draws numeric fields only")
    group = [
        p.removeprefix(path + ".").split(".")[0] for p in targets() if p.startswith(path + ".")
    ]
    if group:
        return _raise(
            f"'{path}' is a group; name one of its fields: {', '.join(dict.fromkeys(group))}"
        )
    hint = did_you_mean(path, targets(), cutoff=0.75)
    if not hint:
        # list what the deepest known prefix of the path holds, one level down
        parts = path.split(".")
        for n in range(len(parts) - 1, 0, -1):
            prefix = ".".join(parts[:n]) + "."
            below = {
                p.removeprefix(prefix).split(".")[0] for p in targets() if p.startswith(prefix)
            }
            if below:
                order = [p.removeprefix(prefix).split(".")[0] for p in targets()]
                hint = f"; {prefix}* takes: {', '.join(sorted(below, key=order.index))}"
                break
        else:
            hint = "; a path starts with sim. or object. (docs/robustness.md)"
    return _raise(f"unknown parameter '{path}'{hint}")


def _raise(message: str) -> Target:
    raise ValueError(message)


def outside(dist: _Dist, lo: float, hi: float) -> str | None:
    """Why ``dist`` does not fit in [lo, hi] (more than TAIL of it beyond), or None."""
    below, above = dist.mass(-math.inf, lo), dist.mass(hi, math.inf)
    if max(below, above) <= TAIL:
        return None
    side, limit = ("below the minimum of", lo) if below >= above else ("above the limit of", hi)
    return f"{dist} puts {100 * max(below, above):.3g} % of its draws {side} {limit:g}"


# -- checks the models cannot make alone -----------------------------------------------------


def _refs(node: Any, loc: tuple[str | int, ...]) -> list[tuple[tuple[str | int, ...], str]]:
    """Every ``${name}`` below ``node`` with its location."""
    from softgrip_lab.protocol.loader import _substitute  # the loader imports this module

    found: list[tuple[tuple[str | int, ...], str]] = []
    _substitute(node, {}, loc, found)  # with no values, every reference is reported
    return found


def _unit(target: Target) -> str:
    return "" if target.unit == "1" else f" {target.unit}"


def _path_problem(
    doc: SourceDoc, model: Any, name: str, dist: Distribution, swept: Collection[str]
) -> Problem | None:
    """What is wrong with varying ``name`` by ``dist`` in ``model``, if anything."""
    loc, where = ("vary", "parameters", name), f"vary.parameters.{name}"
    try:
        target = find_target(name)
    except ValueError as exc:
        return doc.problem(loc, f"vary.parameters: {exc}", key=True)
    if target.keys[0] == "object" and model.object is None:
        return doc.problem(loc, f"{where}: the protocol has no object: to vary", key=True)
    if dist.apply == "scale":
        why = outside(dist, 0.0, math.inf)
        return (
            doc.problem(loc, f"{where}: a factor (apply: scale) must be positive; {why}")
            if why
            else None
        )
    if dist.apply == "add":
        return None  # the base value is the rig's: checked when the run starts
    raw = (doc.data.get("object") or {}) if target.keys[0] == "object" else {}
    used = [n for _, n in _refs(raw.get(target.keys[-1]) if isinstance(raw, dict) else None, ())]
    if any(n in swept for n in used):
        return doc.problem(
            loc,
            f"{where}: {target.path} is swept; apply: add draws an offset "
            "around each sweep point's value",
        )
    why = outside(dist, target.low, target.high)
    if why is None:
        return None
    return doc.problem(
        loc,
        f"{where}: {why}; truncate it with low: and high: inside "
        f"{target.low:g}..{target.high:g}{_unit(target)}",
    )


def vary_problems(doc: SourceDoc, model: Any, swept: Collection[str]) -> list[Problem]:
    """Located problems of a validated protocol's ``vary:`` section (paths, limits, refs)."""
    vary: Vary | None = getattr(model, "vary", None)
    if vary is None:
        return []
    found = [
        doc.problem(
            loc,
            f"vary: '${{{n}}}' refers to the swept parameter '{n}'; the draws "
            "are the same for the whole sweep",
        )
        for loc, n in _refs(doc.data.get("vary"), ("vary",))
        if n in swept
    ]
    for name, dist in vary.parameters.items():
        problem = _path_problem(doc, model, name, dist, swept)
        if problem is not None:
            found.append(problem)
    return found
