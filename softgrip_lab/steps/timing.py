"""Step kinds about time, the operator and the arm: wait, prompt, pull."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field

from softgrip_lab.core.errors import TrialFailed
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
