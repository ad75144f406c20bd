"""The protocol language: pydantic models for everything a protocol file may say.

A protocol is rig-independent: it names fingers, an object, steps and measures, never a device.
The ``steps`` list is a discriminated union over every registered step kind (built-in and
plug-in), so :func:`protocol_model` builds the top-level model once the registry is loaded.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import lru_cache
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, create_model

from softgrip_lab.control.finger import Mode
from softgrip_lab.control.settings import FingerSettings
from softgrip_lab.core.columns import FORCE_SIGNALS
from softgrip_lab.core.names import FingerName
from softgrip_lab.protocol.blocks import MAX_TIMES
from softgrip_lab.protocol.derived import DerivedMeasure
from softgrip_lab.protocol.events import EVENTS, EventKind
from softgrip_lab.protocol.expectations import CheckSection, Expectation
from softgrip_lab.protocol.limits import ProtocolLimits
from softgrip_lab.protocol.vary import Vary
from softgrip_lab.steps.step_registry import step_kinds

Scalar = float | int | bool | str
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$"


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class SweepRange(_Model):
    """An inclusive arithmetic range of sweep values: start, start+step, ..., stop."""

    start: float = Field(description="First value.")
    stop: float = Field(description="Last value (included when the steps land on it).")
    step: float = Field(gt=0, description="Increment between values.")

    def count(self) -> float:
        """How many values the range has, computed without building them: 0 when stop is below
        start, ``inf`` when there are too many to count exactly (1e308 in steps of 1)."""
        span = (self.stop - self.start) / self.step  # inf when it overflows (step: 1e-320)
        if math.isinf(span) and math.isfinite(self.stop / self.step - self.start / self.step):
            span = self.stop / self.step - self.start / self.step  # -1e308..1e308: the span
        if not math.isfinite(span) or span >= 2.0**52:
            return math.inf
        return max(math.floor(span + 1e-9) + 1, 0)

    def values(self, limit: int = 10_000_000) -> list[float]:
        """The values of the range, rounded to kill float drift (0.1 * 3 -> 0.3); ValueError
        beyond ``limit`` values (count them first with :meth:`count`)."""
        n = self.count()
        if n > limit:
            raise ValueError(f"the range {self} has more than {limit} values")
        return [round(self._value(i), 12) for i in range(int(n))]

    def _value(self, i: int) -> float:
        """start + i * step; each value lies between two finite bounds, so where the sum
        overflows (-1e308 + 2 * 1e308) it is taken in halves."""
        value = self.start + i * self.step
        return value if math.isfinite(value) else (self.start / 2 + i * (self.step / 2)) * 2

    def __str__(self) -> str:
        return f"{self.start:g}..{self.stop:g} in steps of {self.step:g}"


class Sweep(_Model):
    """The sweep points, grid x zip x points (the grid outermost, the listed points innermost),
    and a number of repeats per point."""

    grid: dict[str, list[Scalar] | SweepRange] = Field(
        default_factory=dict, description="Values per swept parameter; several give the product."
    )
    zip: dict[str, list[Scalar]] = Field(
        default_factory=dict,
        description="Equal-length value lists varied together: point k takes the k-th value "
        "of each; crossed with the grid.",
    )
    points: list[dict[str, Scalar]] = Field(
        default_factory=list,
        description="Explicit points, each a mapping of the same parameters to values; "
        "crossed with the grid and the zip.",
    )
    repeats: int = Field(1, ge=1, le=10_000, description="Trials per grid point.")


class ObjectSpec(_Model):
    """The object the fingers touch: a cylinder standing on the plate, load cell or arm."""

    shape: Literal["cylinder"] = Field("cylinder", description="Object shape.")
    radius_mm: float = Field(
        gt=0, le=100, description="Cylinder radius (mm).", json_schema_extra={"unit": "mm"}
    )
    height_mm: float = Field(
        84, gt=0, le=500, description="Cylinder height (mm).", json_schema_extra={"unit": "mm"}
    )
    x_mm: float = Field(
        ge=-150,
        le=150,
        description="Centre X in the rig frame (mm), 0 on the gripper axis.",
        json_schema_extra={"unit": "mm"},
    )
    y_mm: float = Field(
        ge=-100,
        le=400,
        description="Centre Y in the rig frame (mm).",
        json_schema_extra={"unit": "mm"},
    )
    mount: Literal["plate", "loadcell", "arm"] = Field(
        "loadcell", description="What carries the object: the plate, the load cell, or the arm."
    )
    fixed: bool = Field(True, description="False: the object may slide on the plate.")


class ControllerOverrides(_Model):
    """Per-protocol overrides of the rig's controller gains (docs/control-law.md)."""

    K_t: float | None = Field(None, gt=0, le=10, description="Tracking gain K_t.")
    z_t: float | None = Field(None, ge=-1, lt=1, description="Tracking zero z_t.")
    K_f: float | None = Field(None, gt=0, le=10, description="Force gain K_f.")
    z_f: float | None = Field(None, ge=-1, lt=1, description="Force zero z_f.")
    d_bias_pct: float | None = Field(
        None,
        ge=0,
        le=100,
        description="Dead-zone compensation (%).",
        json_schema_extra={"unit": "%"},
    )
    contact_duty_min_pct: float | None = Field(
        None,
        ge=0,
        le=100,
        description="Duty above which contact may be declared (%).",
        json_schema_extra={"unit": "%"},
    )


class WindowBound(_Model):
    """One end of a measure window: a step's start or end, an event, or a fixed time."""

    step: str | None = Field(None, description="A step id, or a step kind (its first occurrence).")
    edge: Literal["start", "end"] = Field("start", description="Which end of the step.")
    cycle: int | None = Field(
        None,
        ge=0,
        le=999,
        description="With step: the cycle of a step in a repeat: block (0-based); "
        "{step: grasp, cycle: 1} is the step with id grasp.1.",
    )
    event: EventKind | None = Field(
        None,
        description="An event kind of events.jsonl instead of a step: "
        + ", ".join(EVENTS)
        + "; an event that never happened leaves the measure empty.",
    )
    finger: FingerName | None = Field(
        None, description="Whose event (needed with event: contact; else any finger's)."
    )
    to: Mode | None = Field(None, description="With event: mode, the mode changed to.")
    nth: int = Field(1, ge=1, le=100_000, description="Which occurrence of the event, from 1.")
    t_s: float | None = Field(None, ge=0, description="A fixed trial time (s).")
    offset_s: float = Field(
        0, ge=-3600, le=3600, description="Shift of the bound (s).", json_schema_extra={"unit": "s"}
    )


Reduction = Literal[
    "max",
    "min",
    "max_abs",
    "mean",
    "std",
    "first",
    "last",
    "percentile",
    "delta",
    # issue 15: softgrip_lab.data.reduces (data.measures checks that REDUCES names these)
    "argmax_t",
    "argmin_t",
    "at_max_of",
    "integral",
    "rise_time",
    "settling_time",
    "overshoot_pct",
    "crossing_t",
    "count_crossings",
]


class Measure(_Model):
    """A named scalar per trial: a reduction of one sample column over a window."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    signal: str = Field(description="A samples.csv column, e.g. Fy_N or F1_error_deg.")
    reduce: Reduction | None = Field(
        None,
        description="How to reduce the window to one number (required unless at_max_of is "
        "given); results in s: argmax_t argmin_t rise_time settling_time crossing_t; "
        "integral: the signal's unit x s; overshoot_pct: %; count_crossings: a count.",
    )
    q: float | None = Field(None, ge=0, le=100, description="Percentile (with reduce: percentile).")
    at_max_of: str | None = Field(
        None,
        description="Another column: the signal's value when that one peaks in the window "
        "(reduce: at_max_of, which may be left out).",
    )
    band_pct: float | None = Field(
        None,
        gt=0,
        le=100,
        description="Settling band, % of the step (with reduce: settling_time).",
        json_schema_extra={"unit": "%"},
    )
    level: float | None = Field(
        None, description="Level, in the signal's unit (with crossing_t, count_crossings)."
    )
    abs: bool = Field(False, description="Reduce |signal| instead of the signal.")
    start: WindowBound | None = Field(None, alias="from", description="Window start; trial start.")
    end: WindowBound | None = Field(None, alias="to", description="Window end; trial end.")

    @property
    def reduction(self) -> str:
        """The reduce: ``reduce``, else ``at_max_of`` (validation requires one of them)."""
        return self.reduce or "at_max_of"


ArxOutput = Literal["a1", "a2", "b1", "b2", "dc_gain", "fit_pct", "max_pole"]


def uses_forces(measures: Mapping[str, Measure | ArxMeasure | DerivedMeasure]) -> bool:
    """Whether a measure reads a force column (its signal, or at_max_of's other one): the
    trial then keeps forces.csv."""
    return any(
        isinstance(m, Measure) and ({m.signal, m.at_max_of} & FORCE_SIGNALS)
        for m in measures.values()
    )


class ArxMeasure(_Model):
    """A named scalar per trial from an ARX identification of one finger's open-loop ticks
    (a ``prbs`` step) in the window: a coefficient, the DC gain (deg/%), the fit on held-out
    data (%) or the largest pole magnitude. ``sglab identify`` writes the whole model."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    identify: Literal["arx"] = Field(
        description="The analysis: arx (least squares with "
        "instrumental variables, the paper's eq. 2)."
    )
    finger: FingerName = Field(description="Whose duty -> bending to identify.")
    output: ArxOutput = Field(description="Which number of the identified model to record.")
    na: int = Field(2, ge=1, le=4, description="Order of A(z).")
    nb: int = Field(2, ge=1, le=4, description="Number of B(z) coefficients.")
    nk: int = Field(1, ge=0, le=5, description="Input delay (samples).")
    holdout: float = Field(
        0.3, ge=0.1, le=0.9, description="Share of the window, at its end, held out for fit_pct."
    )
    dead_zone_pct: float | None = Field(
        None,
        ge=0,
        le=100,
        description="Valve dead zone removed from the duty (%); default: "
        "the controller's d_bias_pct.",
        json_schema_extra={"unit": "%"},
    )
    start: WindowBound | None = Field(None, alias="from", description="Window start; trial start.")
    end: WindowBound | None = Field(None, alias="to", description="Window end; trial end.")


def _measure_kind(value: Any) -> str:
    """Which measure model a mapping is: an identification or a derived measure if it names
    one (``identify:``, ``expr:``), else a signal's."""
    for key, kind in (("identify", "identify"), ("expr", "derived")):
        has = value.get(key) if isinstance(value, dict) else getattr(value, key, None)
        if has is not None:
            return kind
    return "signal"


AnyMeasure = Annotated[
    Union[  # noqa: UP007
        Annotated[Measure, Tag("signal")],
        Annotated[ArxMeasure, Tag("identify")],
        Annotated[DerivedMeasure, Tag("derived")],
    ],
    Discriminator(_measure_kind),
]


class RepeatBody(_Model):
    """A block of steps run ``times`` times (``repeat: {times: 3, steps: [...]}``); blocks
    nest, ``${cycle}`` is the innermost block's cycle (0-based), ids become ``ID.K``."""

    times: int = Field(ge=1, le=MAX_TIMES, description="How many cycles (a literal number).")
    steps: list[dict[str, Any]] = Field(
        min_length=1,
        description="The steps of one cycle, any kind, blocks included; written out at load "
        "time, so the run's protocol.yaml and events.jsonl show each cycle's steps.",
    )


class RepeatBlock(_Model):
    """An item of ``steps`` that is a ``repeat:`` block instead of a step."""

    repeat: RepeatBody = Field(description="The block: times and steps.")


class ProtocolBase(_Model):
    """Everything of a protocol but its steps (which depend on the registered step kinds)."""

    name: str = Field(pattern=NAME_PATTERN, description="Protocol name; names the run folder.")
    description: str = Field("", max_length=4000, description="What the protocol does and why.")
    parameters: dict[str, Scalar] = Field(
        default_factory=dict, description="Named values with defaults, used as ${name} in steps."
    )
    sweep: Sweep | None = Field(
        None, description="Grid, zipped lists and listed points of parameter values, and repeats."
    )
    vary: Vary | None = Field(
        None,
        description="Twin and object parameters drawn from distributions, `samples` "
        "draws per sweep point (a robustness study; docs/robustness.md).",
    )
    object: ObjectSpec | None = Field(None, description="The object; none: free fingers.")
    fingers: dict[FingerName, FingerSettings] = Field(
        default_factory=dict, description="Per-finger settings overriding the rig's (e_tr_deg)."
    )
    controller: ControllerOverrides = Field(
        default_factory=ControllerOverrides, description="Controller gain overrides."
    )
    measures: dict[str, AnyMeasure] = Field(
        default_factory=dict, description="Named scalars per trial, written to summary.csv."
    )
    on_failure: Literal["continue", "stop"] | None = Field(
        None,
        description="After a failed or aborted trial: go on with the sweep or stop it; "
        "default: continue in simulation, stop on a hardware rig.",
    )
    limits: ProtocolLimits = Field(
        default_factory=ProtocolLimits,
        description="Limits tighter than the rig's (a protocol may never loosen them).",
    )
    expect: dict[str, Expectation] | None = Field(
        None,
        description="Per measure, the band each completed trial's value must lie in; "
        "summary.csv's expect_failed names the ones outside, and sglab run exits 1.",
    )
    check: CheckSection | None = Field(
        None, description="What sglab check runs on the twin (default: one trial per point)."
    )


@lru_cache(maxsize=1)
def protocol_model() -> type[ProtocolBase]:
    """The top-level protocol model with ``steps`` as a union of every registered step kind."""
    kinds = tuple(step_kinds().values())
    step_union: Any = kinds[0] if len(kinds) == 1 else Union[kinds]  # noqa: UP007
    step_type = Annotated[step_union, Field(discriminator="kind")]
    return create_model(
        "Protocol",
        __base__=ProtocolBase,
        __doc__="A softgrip-lab experiment protocol.",
        steps=(
            list[step_type],
            Field(
                min_length=1,
                max_length=1000,
                description="Ordered steps; an item may be a repeat: block (written out "
                "at load time: the limit counts the steps it writes).",
            ),
        ),
    )
