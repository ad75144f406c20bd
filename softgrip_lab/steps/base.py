"""The base of every step kind, and the context a step sees while it runs.

A step is a pydantic model (its fields are the protocol language) with its behaviour next to
it: :meth:`Step.run` is a generator the engine advances once per tick, in the style of bluesky's
plans. A step that yields nothing completes within the tick it started in (non-blocking steps
such as ``ramp`` or ``hold``); a step ends when its generator returns and fails by raising
:class:`~softgrip_lab.core.errors.TrialFailed`.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any, Literal, Protocol

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr

from softgrip_lab.control.finger import FingerController
from softgrip_lab.core.interfaces import Arm
from softgrip_lab.core.names import FINGERS

FingerSel = Literal["F1", "F2", "both"]
StepRun = Generator[None, None, None]  # a generator: the engine closes an unfinished one


class Answer(Protocol):
    """The operator's answer to a prompt, polled once per tick."""

    def answered(self) -> bool:
        """True once the operator has answered; raises what the operator raised."""
        ...


class StepContext(Protocol):
    """What a running step may touch: the fingers' controllers, the samples, the arm, the clock,
    the log."""

    simulated: bool
    Ts_s: float

    @property
    def now(self) -> float:
        """Trial time (s) of the current tick."""
        ...

    def finger(self, name: str) -> FingerController:
        """The background controller of finger ``name``."""
        ...

    def bending(self, name: str) -> float:
        """The latest bending measurement of a finger (deg); NaN when missing."""
        ...

    def signal(self, column: str) -> float:
        """This tick's value of a numeric sample column (its ``samples.csv`` row, the force
        columns from the latest load-cell reading); NaN when missing."""
        ...

    @property
    def arm(self) -> Arm:
        """The arm carrying the object (a stub on rigs without one)."""
        ...

    def log(self, event: str, **data: Any) -> None:
        """Append an event to the trial's ``events.jsonl``."""
        ...

    def prompt(self, message: str) -> Answer:
        """Ask the operator without waiting: answered at once in simulation; on a real rig the
        step polls the answer once per tick while the loop goes on."""
        ...


def fingers_of(sel: FingerSel) -> tuple[str, ...]:
    """The finger names a selection denotes."""
    return FINGERS if sel == "both" else (sel,)


class Step(BaseModel):
    """A protocol step: its fields, then its behaviour in :meth:`run`."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    kind: str
    id: str | None = Field(
        None,
        description="Optional name of this step, for measure windows (`from: {step: ID}`).",
        pattern=r"^[A-Za-z_][A-Za-z0-9_.-]*$",
    )
    when: str | None = Field(
        None,
        max_length=1000,
        description="Run this step only where this condition over parameters holds at the "
        'sweep point, e.g. "${preshape_deg} > 0"; otherwise it is skipped (event step_skipped).',
    )
    # Set by the loader on the steps of one trial, never written in a protocol: whether the
    # step's ``when:`` is false at this sweep point, and the cycles of the ``repeat:`` blocks
    # it was written out from (outermost first), which its events carry.
    _skipped: bool = PrivateAttr(False)
    _cycles: tuple[int, ...] = PrivateAttr(())

    def place(self, skipped: bool, cycles: tuple[int, ...]) -> None:
        """Mark this step of one trial as skipped or not, and give it its blocks' cycles."""
        self._skipped, self._cycles = skipped, cycles

    @property
    def skipped(self) -> bool:
        """True when the step's ``when:`` condition is false in this trial."""
        return self._skipped

    def event_tags(self) -> dict[str, Any]:
        """What the step's events carry besides index, kind and id: ``cycle`` (the innermost
        block's) and, in nested blocks, ``cycles`` (outermost first); nothing outside blocks."""
        if not self._cycles:
            return {}
        tags: dict[str, Any] = {"cycle": self._cycles[-1]}
        if len(self._cycles) > 1:
            tags["cycles"] = list(self._cycles)
        return tags

    def run(self, ctx: StepContext) -> StepRun:
        """Advance the step; yield once per tick until done."""
        raise NotImplementedError
        yield  # pragma: no cover


def wait_ticks(ctx: StepContext, duration_s: float) -> StepRun:
    """Yield until ``duration_s`` of trial time has passed (at least one tick if > 0)."""
    t_end = ctx.now + duration_s - 1e-9
    while ctx.now < t_end:
        yield
