"""Step kinds for system identification: ``prbs`` drives a finger open loop."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from softgrip_lab.control.arx import prbs
from softgrip_lab.steps.base import FingerSel, Step, StepContext, StepRun, fingers_of
from softgrip_lab.steps.step_registry import register_step


@register_step
class PrbsStep(Step):
    """Pseudo-random duty sequence on a free finger in open loop, for ARX identification."""

    kind: Literal["prbs"] = "prbs"
    finger: FingerSel = Field(description="Finger(s) to excite; each gets its own sequence.")
    levels_pct: list[Annotated[float, Field(ge=0, le=100)]] = Field(
        default_factory=lambda: [30.0, 70.0],
        min_length=2,
        max_length=16,
        description="Duty levels (%) to switch between; keep them above the valve dead zone.",
        json_schema_extra={"unit": "%"},
    )
    bit_s: float = Field(
        0.3,
        gt=0,
        le=60,
        description="How long each level is held (s); about the plant's time "
        "constant excites it best.",
        json_schema_extra={"unit": "s"},
    )
    duration_s: float = Field(
        gt=0, le=3600, description="Length of the sequence (s).", json_schema_extra={"unit": "s"}
    )
    seed: int = Field(0, ge=0, description="Seed of the sequence (F2 uses seed + 1).")

    def run(self, ctx: StepContext) -> StepRun:
        """Command the sequence tick by tick, then vent the finger(s)."""
        n = round(self.duration_s / ctx.Ts_s)
        bit = max(1, round(self.bit_s / ctx.Ts_s))
        fingers = fingers_of(self.finger)
        seqs = {f: prbs(n, bit, self.levels_pct, self.seed + i) for i, f in enumerate(fingers)}
        ctx.log("prbs", fingers=list(fingers), levels_pct=self.levels_pct, bit_samples=bit, n=n)
        for k in range(n):
            for f in fingers:
                ctx.finger(f).open_loop(float(seqs[f][k]))
            yield
        for f in fingers:
            ctx.finger(f).release()
