"""Step kinds about time, signals, the operator and the arm: wait, wait_until, prompt, pull."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator, model_validator

from softgrip_lab.core.columns import NUMERIC_COLUMNS, SAMPLE_COLUMNS
from softgrip_lab.core.errors import TrialFailed
from softgrip_lab.core.names import did_you_mean
from softgrip_lab.steps.base import Step, StepContext, StepRun, wait_ticks
from softgrip_lab.steps.step_registry import register_step

Axis = Literal["+X", "-X", "+Y", "-Y", "+Z", "-Z"]


@register_step
class WaitStep(Step):
    """Let time pass; the fingers' controllers keep running."""

    kind: Literal["wait"] = "wait"
    duration_s: float = Field(
        gt=0, le=3600, description="How long to wait (s).", json_schema_extra={"unit": "s"}
    )

    def run(self, ctx: StepContext) -> StepRun:
        """Yield until the duration has passed."""
        yield from wait_ticks(ctx, self.duration_s)


@register_step
class WaitUntilStep(Step):
    """Block until a sample or force column has been above (or below) a value for for_s.

    The column is read once per tick from that tick's ``samples.csv`` row (the force columns at
    the latest load-cell reading); a missing value (NaN) never meets the condition and breaks a
    hold.
    """

    kind: Literal["wait_until"] = "wait_until"
    signal: str = Field(
        description="The column to watch: any numeric samples.csv column (F1_y_deg, F_N, "
        "obj_disp_mm, t_s, ...; the sample columns below), read once per tick.",
        json_schema_extra={"enum": [c for c in SAMPLE_COLUMNS if c in NUMERIC_COLUMNS]},
    )
    above: float | None = Field(
        None,
        description="Wait until the signal is above this (strictly), in the signal's unit "
        "(deg, N, mm, %, s: the column name's suffix); give above or below.",
    )
    below: float | None = Field(
        None,
        description="Wait until the signal is below this (strictly), in the signal's unit; "
        "give above or below.",
    )
    for_s: float = Field(
        0,
        ge=0,
        le=3600,
        description="How long the condition must hold without a break (s); 0: the first tick "
        "it holds.",
        json_schema_extra={"unit": "s"},
    )
    timeout_s: float = Field(
        gt=0,
        le=3600,
        description="Fail the trial if the condition has not held for for_s by then (s).",
        json_schema_extra={"unit": "s"},
    )

    @field_validator("signal")
    @classmethod
    def _known_column(cls, name: str) -> str:
        if name in NUMERIC_COLUMNS:
            return name
        if name in SAMPLE_COLUMNS:
            raise ValueError(f"signal '{name}' is text (a mode name), not a number")
        hint = did_you_mean(name, sorted(NUMERIC_COLUMNS)) or (
            f"; one of: {', '.join(c for c in SAMPLE_COLUMNS if c in NUMERIC_COLUMNS)}"
        )
        raise ValueError(f"unknown signal '{name}'{hint}")

    @model_validator(mode="after")
    def _one_condition(self) -> WaitUntilStep:
        given = [n for n in ("above", "below") if getattr(self, n) is not None]
        if len(given) != 1:
            raise ValueError(
                f"give exactly one of above, below (got {' and '.join(given) or 'neither'})"
            )
        if self.for_s > self.timeout_s:
            raise ValueError(
                f"for_s = {self.for_s:g} s is longer than timeout_s = {self.timeout_s:g} s: "
                "the condition could never hold long enough"
            )
        return self

    def holds(self, value: float) -> bool:
        """Whether one reading meets the condition (NaN, a missing reading, never does)."""
        if self.above is not None:
            return value > self.above
        return self.below is not None and value < self.below

    def run(self, ctx: StepContext) -> StepRun:
        """Yield once per tick until the condition has held for ``for_s``; fail at the timeout."""
        t_end = ctx.now + self.timeout_s - 1e-9
        since: float | None = None  # the tick from which the condition has held without a break
        while True:
            value = ctx.signal(self.signal)
            since = (ctx.now if since is None else since) if self.holds(value) else None
            if since is not None and ctx.now - since >= self.for_s - 1e-9:
                return
            if ctx.now >= t_end:
                raise TrialFailed(self._timeout_reason(value))
            yield

    def _timeout_reason(self, value: float) -> str:
        """What was waited for, for how long, and where the signal was last, with units."""
        op, bound = (">", self.above) if self.above is not None else ("<", self.below)
        unit = column_unit(self.signal)
        held = f" for for_s = {self.for_s:g} s" if self.for_s else ""
        last = "no value" if math.isnan(value) else f"last value: {value:g}{unit}"
        return (
            f"wait_until: {self.signal} {op} {bound:g}{unit} did not hold{held} within "
            f"timeout_s = {self.timeout_s:g} s ({last})"
        )


def column_unit(column: str) -> str:
    """`` unit`` of a sample column, from its name's suffix (``""`` for step and contact)."""
    for suffix, unit in (("_deg", "deg"), ("_pct", "%"), ("_mm", "mm"), ("_N", "N"), ("_s", "s")):
        if column.endswith(suffix):
            return f" {unit}"
    return ""


@register_step
class PromptStep(Step):
    """An operator message; waits for Enter on a real rig, continues at once in simulation.

    While it waits, every tick goes on: the fingers' controllers, limits, contact detection,
    samples.
    """

    kind: Literal["prompt"] = "prompt"
    message: str = Field(min_length=1, max_length=500, description="What the operator should do.")
    timeout_s: float | None = Field(
        None,
        gt=0,
        le=86_400,
        description="Fail the trial (which vents) if the operator has not answered within this "
        "(s); none: wait as long as it takes.",
        json_schema_extra={"unit": "s"},
    )

    def run(self, ctx: StepContext) -> StepRun:
        """Show the message, then yield once per tick until the operator answers."""
        ctx.log("prompt", message=self.message)
        answer = ctx.prompt(self.message)
        t0 = ctx.now
        t_end = math.inf if self.timeout_s is None else t0 + self.timeout_s - 1e-9
        while not answer.answered():
            if ctx.now >= t_end:
                raise TrialFailed(
                    f"prompt: no answer from the operator within timeout_s = "
                    f"{self.timeout_s:g} s to {self.message!r}"
                )
            yield
        if ctx.now > t0:  # in simulation nothing waits, and the events stay as they were
            ctx.log("prompt_answered", waited_s=round(ctx.now - t0, 9))


@register_step
class PullStep(Step):
    """Move the arm (and the object it carries) along an axis; blocks until the move is done."""

    kind: Literal["pull"] = "pull"
    axis: Axis = Field(
        "-Y",
        description="Direction of the move in the arm's frame (the paper's: -Y pulls the "
        "object out past the fingertips; see docs/simulated-rig.md).",
    )
    speed_mm_s: float = Field(
        gt=0,
        le=100,
        description="Constant speed of the move (mm/s); the paper pulls at 50.",
        json_schema_extra={"unit": "mm/s"},
    )
    distance_mm: float = Field(
        gt=0, le=300, description="Length of the move (mm).", json_schema_extra={"unit": "mm"}
    )
    timeout_s: float | None = Field(
        None,
        gt=0,
        le=600,
        description="Fail if the move takes longer (s); default: twice its nominal duration + 1 s.",
        json_schema_extra={"unit": "s"},
    )

    def run(self, ctx: StepContext) -> StepRun:
        """Start the move and yield until the arm reports it finished."""
        limit = self.timeout_s or 2 * self.distance_mm / self.speed_mm_s + 1.0
        t_end = ctx.now + limit
        ctx.arm.start_move(self.axis, self.speed_mm_s, self.distance_mm)
        yield
        while ctx.arm.is_moving():
            if ctx.now >= t_end:
                ctx.arm.stop()
                raise TrialFailed(f"pull: the arm did not finish its move within {limit:g} s")
            yield
