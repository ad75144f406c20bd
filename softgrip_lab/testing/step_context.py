"""A scripted, I/O-free :class:`~softgrip_lab.steps.base.StepContext`: one step kind, one unit test.

Written from the step contract in ``softgrip_lab.steps.base``, not from the tick loop: tick ``k``
is at ``t = k * Ts_s``; on every tick the fingers' controllers first take that tick's bending
(the background of every step), then the current step's generator is advanced once. A step
that returns without yielding ends within the tick it started in, and the next step starts in
that same tick. The test scripts what the context reads (bending per finger, the other sample
columns, the arm's motion, the operator's answers, the tick period) and reads back what the step
commanded (each finger's reference, mode, duty and mu, the arm's moves and stops, the events it
logged).
mypy checks the fake against the StepContext Protocol where :meth:`FakeStepContext.run` passes
it to ``Step.run``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from softgrip_lab.control.finger import FingerController, FingerOutput, Mode
from softgrip_lab.control.settings import ControllerGains, FingerSettings
from softgrip_lab.core.columns import FINGER_FIELDS
from softgrip_lab.core.names import FINGERS
from softgrip_lab.steps.base import Step, StepRun

Bending = float | Sequence[float] | Callable[[float], float]
"""A finger's scripted bending (deg): a constant, one value per tick (the last one held after
the end), or a function of trial time; NaN is a missing measurement."""

PAPER_E_TR_DEG: Mapping[str, float] = {"F1": 3.88, "F2": 4.71}
"""The paper's contact thresholds, the rig file's defaults (deg)."""


@dataclass(frozen=True)
class Move:
    """One ``Arm.start_move`` the step commanded."""

    t_s: float
    axis: str
    speed_mm_s: float
    distance_mm: float


_AXES = {"X": 0, "Y": 1, "Z": 2}


class FakeArm:
    """An :class:`~softgrip_lab.core.interfaces.Arm` that moves at the commanded speed, one tick at
    a time; ``stall_after_mm`` blocks it there (still moving, never finishing); ``lag_ticks``: a
    move shows (is_moving) and starts only that many ticks after it was commanded."""

    def __init__(self, stall_after_mm: float | None = None, lag_ticks: int = 0) -> None:
        self.stall_after_mm = stall_after_mm
        self.lag_ticks = lag_ticks
        self._pending = 0
        self.moves: list[Move] = []
        self.stops: list[float] = []
        self.closed = False
        self._pos = [0.0, 0.0, 0.0]
        self._move: Move | None = None
        self._done_mm = 0.0
        self._now = 0.0

    def start_move(self, axis: str, speed_mm_s: float, distance_mm: float) -> None:
        """Record the move; it progresses on the following ticks."""
        self._move = Move(self._now, axis, speed_mm_s, distance_mm)
        self.moves.append(self._move)
        self._done_mm = 0.0
        self._pending = self.lag_ticks

    def is_moving(self) -> bool:
        """True while the last move, once it shows, has not covered its distance."""
        return self._move is not None and self._pending == 0

    def stop(self) -> None:
        """Stop at once where the arm is."""
        self.stops.append(self._now)
        self._move = None

    def position_mm(self) -> tuple[float, float, float]:
        """Where the arm is relative to the trial's start (mm)."""
        x, y, z = self._pos
        return (x, y, z)

    def velocity_mm_s(self) -> tuple[float, float, float]:
        """The commanded velocity now (mm/s): zero unless a move is under way."""
        v = [0.0, 0.0, 0.0]
        move = self._move
        if move is not None and self.is_moving() and not self._stalled():
            sign = -1.0 if move.axis[0] == "-" else 1.0
            v[_AXES[move.axis[1]]] = sign * move.speed_mm_s
        return (v[0], v[1], v[2])

    def close(self) -> None:
        """Stop and mark the arm closed."""
        self.stop()
        self.closed = True

    def advance(self, t_s: float, dt_s: float) -> None:
        """Move on by one tick of ``dt_s`` to trial time ``t_s``."""
        self._now = t_s
        move = self._move
        if move is None:
            return
        if self._pending > 0:
            self._pending -= 1
            return
        reach = move.distance_mm
        if self.stall_after_mm is not None:
            reach = min(reach, self.stall_after_mm)
        step = max(min(move.speed_mm_s * dt_s, reach - self._done_mm), 0.0)
        self._pos[_AXES[move.axis[1]]] += -step if move.axis[0] == "-" else step
        self._done_mm += step
        if self._done_mm >= move.distance_mm - 1e-9:
            self._move = None

    def _stalled(self) -> bool:
        return self.stall_after_mm is not None and self._done_mm >= self.stall_after_mm - 1e-9


class ScriptedAnswer:
    """A prompt's answer: given after ``after_ticks`` polls (None: never); may raise instead."""

    def __init__(self, after_ticks: int | None, error: BaseException | None = None) -> None:
        self._left = after_ticks
        self._error = error
        self.polls = 0

    def answered(self) -> bool:
        """True once the scripted number of polls has passed; then raises ``error`` if set."""
        self.polls += 1
        if self._left is None or self.polls <= self._left:
            return False
        if self._error is not None:
            raise self._error
        return True


@dataclass(frozen=True)
class FingerState:
    """What one finger's controller was left with at the end of a tick."""

    mode: Mode
    ref_deg: float
    duty_pct: float
    mu: float
    in_contact: bool


@dataclass(frozen=True)
class TickRecord:
    """One tick: the controllers' outputs (from the tick's bending), then the state the step
    left them in after it was advanced."""

    k: int
    t_s: float
    outputs: dict[str, FingerOutput]
    after: dict[str, FingerState] = field(default_factory=dict)


class FakeStepContext:
    """A :class:`~softgrip_lab.steps.base.StepContext` on scripted readings, for one step's test.

    ``bending`` scripts each finger (default 0 deg); the fingers' controllers are the real ones
    (gains and e_tr as given, else the paper's), so contact detection, force mode and the
    duty clamps behave as on a rig. ``signals`` scripts other sample columns (``F_N``,
    ``obj_disp_mm``, ...) the same way; an unscripted one reads NaN. Tick 0 has been read when
    the context is made.
    """

    def __init__(
        self,
        bending: Mapping[str, Bending] | None = None,
        *,
        Ts_s: float = 0.1,
        simulated: bool = True,
        gains: ControllerGains | None = None,
        e_tr_deg: Mapping[str, float] = PAPER_E_TR_DEG,
        arm: FakeArm | None = None,
        answers: Sequence[ScriptedAnswer] = (),
        signals: Mapping[str, Bending] | None = None,
    ) -> None:
        self.simulated = simulated
        self.Ts_s = Ts_s
        self.controllers = {
            f: FingerController(gains or ControllerGains(), FingerSettings(e_tr_deg=e_tr_deg[f]))
            for f in FINGERS
        }
        self.script: dict[str, Bending] = {**dict.fromkeys(FINGERS, 0.0), **(bending or {})}
        self.signals: dict[str, Bending] = dict(signals or {})
        self.fake_arm = arm or FakeArm()
        self.events: list[dict[str, Any]] = []
        self.prompts: list[str] = []
        self.history: list[TickRecord] = []
        self._answers = list(answers)
        self._y: dict[str, float] = {}
        self.k = 0
        self._read()

    # -- the StepContext interface --------------------------------------------------------

    @property
    def now(self) -> float:
        """Trial time of the current tick, k * Ts_s (s)."""
        return round(self.k * self.Ts_s, 9)

    def finger(self, name: str) -> FingerController:
        """The controller of finger ``name``."""
        return self.controllers[name]

    def bending(self, name: str) -> float:
        """This tick's scripted bending of ``name`` (deg); NaN when missing."""
        return self._y[name]

    def signal(self, column: str) -> float:
        """This tick's value of a sample column: ``t_s``, a finger's column from its
        controller's output this tick (``F1_y_deg``, ``F2_duty_pct``, ...), else the scripted
        one (NaN when not scripted)."""
        if column == "t_s":
            return self.now
        finger, _, name = column.partition("_")
        if finger in FINGERS and name in FINGER_FIELDS and column not in self.signals:
            return float(getattr(self.history[-1].outputs[finger], name))
        script = self.signals.get(column)
        return math.nan if script is None else _value(script, self.k, self.now)

    @property
    def arm(self) -> FakeArm:
        """The scripted arm."""
        return self.fake_arm

    def log(self, event: str, **data: Any) -> None:
        """Record an event at the current tick's time."""
        self.events.append({"event": event, "t_s": self.now, **data})

    def prompt(self, message: str) -> ScriptedAnswer:
        """The next scripted answer (answered at once when none is left)."""
        self.prompts.append(message)
        return self._answers.pop(0) if self._answers else ScriptedAnswer(0)

    # -- driving ----------------------------------------------------------------------------

    def tick(self) -> None:
        """Go to the next tick: the arm moves on, the controllers take the new bending."""
        self._note()
        self.k += 1
        self.fake_arm.advance(self.now, self.Ts_s)
        self._read()

    def run(self, step: Step, max_ticks: int = 100_000) -> int:
        """Drive ``step`` from the current tick to its end, as the tick loop would; returns the
        ticks it blocked for (0: it ended in the tick it started in). Its exceptions propagate;
        a step still running after ``max_ticks`` fails the test."""
        gen: StepRun = step.run(self)
        ticks = 0
        try:
            while self._advance(gen):
                if ticks >= max_ticks:
                    raise AssertionError(f"{step.kind} still running after {max_ticks} ticks")
                self.tick()
                ticks += 1
        finally:
            gen.close()
        return ticks

    def idle(self, ticks: int) -> None:
        """Let ``ticks`` ticks pass with no step (the controllers keep running)."""
        for _ in range(ticks):
            self.tick()

    # -- reading back -----------------------------------------------------------------------

    def outputs(self, finger: str) -> list[FingerOutput]:
        """The controller outputs of ``finger``, one per tick so far."""
        return [r.outputs[finger] for r in self.history]

    def states(self, finger: str) -> list[FingerState]:
        """What ``finger`` was left with at the end of each tick so far (after the step)."""
        self._note()
        return [r.after[finger] for r in self.history]

    def times(self) -> list[float]:
        """The time of every tick so far (s)."""
        return [r.t_s for r in self.history]

    def events_named(self, name: str) -> list[dict[str, Any]]:
        """The logged events called ``name``, in order."""
        return [e for e in self.events if e["event"] == name]

    # -- internals --------------------------------------------------------------------------

    def _advance(self, gen: StepRun) -> bool:
        """Advance ``gen`` once; False when it has returned."""
        try:
            next(gen)
            return True
        except StopIteration:
            return False
        finally:
            self._note()

    def _read(self) -> None:
        """This tick's readings, fed to every controller."""
        t = self.now
        self._y = {f: _value(self.script[f], self.k, t) for f in FINGERS}
        outs = {
            f: c.update(None if math.isnan(self._y[f]) else self._y[f], t)
            for f, c in self.controllers.items()
        }
        self.history.append(TickRecord(self.k, t, outs))

    def _note(self) -> None:
        """Record the controllers' state as the step leaves it in this tick."""
        t = self.now
        self.history[-1].after.update(
            {
                f: FingerState(
                    c.mode,
                    c.reference.value(t) if c.reference is not None else math.nan,
                    c.duty_pct,
                    c.mu,
                    c.in_contact,
                )
                for f, c in self.controllers.items()
            }
        )


def _value(script: Bending, k: int, t: float) -> float:
    """The scripted value at tick ``k`` (time ``t``)."""
    if callable(script):
        return float(script(t))
    if isinstance(script, int | float):
        return float(script)
    return float(script[min(k, len(script) - 1)])
