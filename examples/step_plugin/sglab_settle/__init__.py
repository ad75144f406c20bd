"""A third-party step kind: ``settle`` blocks until the fingers' bending stops changing."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field

from softgrip_lab.core.errors import TrialFailed
from softgrip_lab.steps.base import FingerSel, Step, StepContext, StepRun, fingers_of


class SettleStep(Step):
    """Wait until every selected finger's bending moved less than ``tolerance_deg`` for ``hold_s``."""  # noqa: E501 - `sglab steps` prints this first line as the kind's title

    kind: Literal["settle"] = "settle"
    finger: FingerSel = Field("both", description="Finger(s) to watch.")
    tolerance_deg: float = Field(
        0.5,
        gt=0,
        le=10,
        description="Largest change that counts as still (deg).",
        json_schema_extra={"unit": "deg"},
    )
    hold_s: float = Field(
        1.0,
        gt=0,
        le=60,
        description="How long the fingers must stay still (s).",
        json_schema_extra={"unit": "s"},
    )
    timeout_s: float = Field(
        30,
        gt=0,
        le=600,
        description="Fail the trial if not settled by then (s).",
        json_schema_extra={"unit": "s"},
    )

    def run(self, ctx: StepContext) -> StepRun:
        """Yield until the bending stayed within the tolerance band for ``hold_s``."""
        fingers = fingers_of(self.finger)
        t_end = ctx.now + self.timeout_s
        anchor = {f: ctx.bending(f) for f in fingers}
        since = ctx.now
        while ctx.now - since < self.hold_s - 1e-9:
            if ctx.now >= t_end:
                raise TrialFailed(
                    f"settle: fingers still moving after timeout_s = {self.timeout_s:g} s"
                )
            yield
            moved = [
                f
                for f in fingers
                if abs(ctx.bending(f) - anchor[f]) > self.tolerance_deg
                or math.isnan(ctx.bending(f))
            ]
            if moved:
                anchor = {f: ctx.bending(f) for f in fingers}
                since = ctx.now
        ctx.log("settled", fingers=list(fingers))
