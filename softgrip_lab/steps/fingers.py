"""Step kinds that command the fingers: ramp, move_to, triangle, wait_for_contact, hold, release."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field

from softgrip_lab.control.references import Ramp, Triangle
from softgrip_lab.core.errors import ContactTimeout, TrialFailed
from softgrip_lab.steps.base import FingerSel, Step, StepContext, StepRun, fingers_of, wait_ticks
from softgrip_lab.steps.step_registry import register_step

MU_MAX = 10.0


def _start_point(ctx: StepContext, finger: str) -> float:
    """Where a new reference starts: the live reference when tracking, else the measured bending."""
    ctrl = ctx.finger(finger)
    if ctrl.mode == "tracking" and ctrl.reference is not None:
        return ctrl.reference.value(ctx.now)
    y = ctx.bending(finger)
    return 0.0 if math.isnan(y) else y


def _check_not_in_force(ctx: StepContext, finger: str, what: str) -> None:
    """A finger holding an object cannot take a new reference: that would be a silent release."""
    if ctx.finger(finger).mode == "force":
        raise TrialFailed(
            f"{what}: {finger} is in contact (force mode); release it before giving it a reference"
        )


@register_step
class RampStep(Step):
    """Start a ramp reference on a finger, up or down toward ``to_deg``; the tracking controller
    follows it in the background."""

    kind: Literal["ramp"] = "ramp"
    finger: FingerSel = Field(description="Finger to drive: F1, F2 or both.")
    slope_deg_s: float = Field(
        gt=0,
        le=20,
        description="Speed of the bending reference (deg/s); it rises, or falls "
        "when to_deg lies below the start.",
        json_schema_extra={"unit": "deg/s"},
    )
    to_deg: float | None = Field(
        None,
        ge=0,
        le=120,
        description="Bending at which the ramp stops and holds (deg); none: no end.",
        json_schema_extra={"unit": "deg"},
    )
    from_deg: float | None = Field(
        None,
        ge=0,
        le=120,
        description="Start of the ramp (deg); default: the live reference or the measured bending.",
        json_schema_extra={"unit": "deg"},
    )
    detect_contact: bool = Field(
        True,
        description="Arm the contact detector while the ramp rises (a falling ramp never "
        "detects contact).",
    )

    def run(self, ctx: StepContext) -> StepRun:
        """Give each selected finger its ramp and return at once."""
        for f in fingers_of(self.finger):
            _check_not_in_force(ctx, f, "ramp")
            start = self.from_deg if self.from_deg is not None else _start_point(ctx, f)
            ref = Ramp.toward(start, self.slope_deg_s, ctx.now, self.to_deg)
            ctx.finger(f).start_reference(ref, ctx.now, self.detect_contact)
        yield from ()


@register_step
class MoveToStep(Step):
    """Ramp a finger up or down to a bending and block until its measured bending is there.

    There: within ``tolerance_deg`` of ``bending_deg`` (``both``: both fingers in the same tick);
    the reference goes on to ``bending_deg`` and holds it. The contact detector stays off (grasp
    with ``ramp`` and ``wait_for_contact``); a finger in force mode is refused, as by ``ramp``.
    """

    kind: Literal["move_to"] = "move_to"
    finger: FingerSel = Field(description="Finger(s) to move: F1, F2 or both (waits for both).")
    bending_deg: float = Field(
        ge=0,
        le=120,
        description="Bending to go to (deg), above or below where the finger is; the reference "
        "holds it once there.",
        json_schema_extra={"unit": "deg"},
    )
    slope_deg_s: float = Field(
        gt=0,
        le=20,
        description="Speed of the bending reference toward bending_deg (deg/s).",
        json_schema_extra={"unit": "deg/s"},
    )
    tolerance_deg: float = Field(
        1,
        gt=0,
        le=20,
        description="How close the measured bending must come to bending_deg (deg).",
        json_schema_extra={"unit": "deg"},
    )
    timeout_s: float = Field(
        gt=0,
        le=600,
        description="Fail the trial if the finger(s) are not within tolerance_deg by then (s).",
        json_schema_extra={"unit": "s"},
    )

    def run(self, ctx: StepContext) -> StepRun:
        """Give each finger its ramp (the contact detector off), then wait until all are there."""
        fingers = fingers_of(self.finger)
        for f in fingers:
            _check_not_in_force(ctx, f, "move_to")
            ref = Ramp.toward(_start_point(ctx, f), self.slope_deg_s, ctx.now, self.bending_deg)
            ctx.finger(f).start_reference(ref, ctx.now, False)
        t_end = ctx.now + self.timeout_s
        while True:
            away = [f for f in fingers if not self._within(ctx.bending(f))]
            if not away:
                return
            if ctx.now >= t_end - 1e-9:
                raise TrialFailed(self._timeout_reason(ctx, away))
            yield

    def _within(self, y: float) -> bool:
        """Whether a measured bending is within tolerance of the target (NaN: not known to be)."""
        return abs(y - self.bending_deg) <= self.tolerance_deg + 1e-9

    def _timeout_reason(self, ctx: StepContext, away: list[str]) -> str:
        """Which fingers did not get there, where they were, the target and the tolerance."""
        where = ", ".join(
            f"{f} with no bending measurement"
            if math.isnan(ctx.bending(f))
            else f"{f} at {ctx.bending(f):.2f} deg"
            for f in away
        )
        return (
            f"move_to: {where}, not within tolerance_deg = {self.tolerance_deg:g} deg of "
            f"bending_deg = {self.bending_deg:g} deg within timeout_s = {self.timeout_s:g} s"
        )


@register_step
class TriangleStep(Step):
    """Triangular bending reference on a finger (tracking validation, threshold calibration)."""

    kind: Literal["triangle"] = "triangle"
    finger: FingerSel = Field(description="Finger to drive: F1, F2 or both.")
    amplitude_deg: float = Field(
        gt=0,
        le=100,
        description="Peak of the triangle above its base (deg).",
        json_schema_extra={"unit": "deg"},
    )
    period_s: float = Field(
        gt=0,
        le=600,
        description="Duration of one up-and-down cycle (s).",
        json_schema_extra={"unit": "s"},
    )
    cycles: int = Field(1, ge=1, le=1000, description="Number of cycles.")
    base_deg: float = Field(
        0,
        ge=0,
        le=100,
        description="Bending at the bottom of the triangle (deg).",
        json_schema_extra={"unit": "deg"},
    )
    delay_s: float = Field(
        0,
        ge=0,
        le=600,
        description="Time shift of this finger's triangle from the step start (s).",
        json_schema_extra={"unit": "s"},
    )
    wait: bool = Field(True, description="Block until the triangle has finished.")

    def run(self, ctx: StepContext) -> StepRun:
        """Start the triangles (no contact detection) and, if ``wait``, block until they end."""
        t0 = ctx.now + self.delay_s
        ref = Triangle(self.base_deg, self.amplitude_deg, self.period_s, self.cycles, t0)
        for f in fingers_of(self.finger):
            _check_not_in_force(ctx, f, "triangle")
            ctx.finger(f).start_reference(ref, ctx.now, False)
        if self.wait:
            yield from wait_ticks(ctx, self.delay_s + self.period_s * self.cycles)


@register_step
class WaitForContactStep(Step):
    """Block until the contact detector of the finger(s) fires; then hold with ``then_mu``."""

    kind: Literal["wait_for_contact"] = "wait_for_contact"
    finger: FingerSel = Field(description="Finger(s) to wait for: F1, F2 or both.")
    timeout_s: float = Field(
        gt=0,
        le=600,
        description="Fail the trial if contact is not detected within this (s).",
        json_schema_extra={"unit": "s"},
    )
    then_mu: float = Field(
        0,
        ge=0,
        le=MU_MAX,
        description="Force multiplier at contact: e_des = mu * e_tr.",
    )

    def run(self, ctx: StepContext) -> StepRun:
        """Set the multiplier the switch will use, then wait for every selected finger."""
        fingers = fingers_of(self.finger)
        for f in fingers:
            ctx.finger(f).set_mu(self.then_mu)
        t_end = ctx.now + self.timeout_s
        while not all(ctx.finger(f).in_contact for f in fingers):
            if ctx.now >= t_end - 1e-9:
                missing = [f for f in fingers if not ctx.finger(f).in_contact]
                raise ContactTimeout(
                    f"wait_for_contact: no contact on {', '.join(missing)} "
                    f"within timeout_s = {self.timeout_s:g} s"
                )
            for f in fingers:
                if ctx.finger(f).mode == "idle":
                    raise TrialFailed(
                        f"wait_for_contact: {f} has no reference (start a ramp first)"
                    )
            yield


@register_step
class HoldStep(Step):
    """Set the force multiplier mu of finger(s) in contact; the force controller keeps holding."""

    kind: Literal["hold"] = "hold"
    finger: FingerSel = Field("both", description="Finger(s) to set: F1, F2 or both.")
    mu: float = Field(ge=0, le=MU_MAX, description="Force multiplier: e_des = mu * e_tr.")
    duration_s: float | None = Field(
        None,
        ge=0,
        le=3600,
        description="Block this long (s); none: return at once.",
        json_schema_extra={"unit": "s"},
    )

    def run(self, ctx: StepContext) -> StepRun:
        """Change the setpoint of each selected finger and optionally wait."""
        for f in fingers_of(self.finger):
            if not ctx.finger(f).in_contact:
                raise TrialFailed(f"hold: {f} is not in contact; wait_for_contact first")
            ctx.finger(f).set_mu(self.mu)
            ctx.log("mu_set", finger=f, mu=self.mu, e_des_deg=ctx.finger(f).e_des_deg)
        if self.duration_s:
            yield from wait_ticks(ctx, self.duration_s)


@register_step
class ReleaseStep(Step):
    """Vent a finger or both: duty 0, mode idle."""

    kind: Literal["release"] = "release"
    finger: FingerSel = Field("both", description="Finger(s) to release: F1, F2 or both.")

    def run(self, ctx: StepContext) -> StepRun:
        """Put each selected finger's controller to idle (0 % duty from this tick on)."""
        for f in fingers_of(self.finger):
            ctx.finger(f).release()
        yield from ()
