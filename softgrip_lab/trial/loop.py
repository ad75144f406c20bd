"""One trial: the tick loop (read -> update -> write -> record -> advance the step) and its cleanup.

The loop follows ros2_control's read / update / write cycle; the per-finger controllers run in
the background of every tick while the current step (a generator, bluesky-style) is advanced
once per tick. Every exit path vents the valves and closes the files.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from softgrip_lab.control.finger import FingerController, FingerOutput
from softgrip_lab.core.columns import SAMPLE_COLUMNS
from softgrip_lab.core.errors import (
    DeviceError,
    LimitExceeded,
    RunInterrupted,
    TrialFailed,
    VentFailed,
)
from softgrip_lab.core.interfaces import Arm, TrialSink
from softgrip_lab.core.interrupts import deferred_signals
from softgrip_lab.core.names import FINGERS
from softgrip_lab.rig.assembly import Reading, Rig
from softgrip_lab.rig.hard_limits import DropoutCounter, LimitChecker
from softgrip_lab.steps.base import StepRun
from softgrip_lab.trial.contact_truth import ContactTruthRecorder
from softgrip_lab.trial.operator import Operator, OperatorAnswer
from softgrip_lab.trial.rt import collect_in_slack, quiet_gc
from softgrip_lab.trial.spec import TrialSpec

#: Where each samples.csv column sits in a row (a step reads one per tick).
_COLUMN_INDEX = {c: i for i, c in enumerate(SAMPLE_COLUMNS)}


def no_ticks() -> dict[str, float | int]:
    """The timing figures of no tick at all (what a run's worst-of starts from)."""
    return {
        "max_lateness_ms": 0.0,
        "p99_lateness_ms": 0.0,
        "median_lateness_ms": 0.0,
        "overruns": 0,
        "missed_deadlines": 0,
        "ticks": 0,
    }


@dataclass
class TickTiming:
    """Lateness of every tick (real-time clock); all zero on the simulated clock."""

    lateness_s: list[float] = field(default_factory=list)

    def stats(self, Ts_s: float) -> dict[str, float | int]:
        """Lateness (ms: median, p99, max), overruns (ticks later than 10 % of Ts) and missed
        deadlines (ticks that woke a whole period or more late)."""
        if not self.lateness_s:
            return no_ticks()
        arr = np.asarray(self.lateness_s)
        return {
            "max_lateness_ms": float(arr.max() * 1e3),
            "p99_lateness_ms": float(np.percentile(arr, 99) * 1e3),
            "median_lateness_ms": float(np.median(arr) * 1e3),
            "overruns": int((arr > 0.1 * Ts_s).sum()),
            "missed_deadlines": int((arr >= Ts_s).sum()),
            "ticks": int(arr.size),
        }


class TrialContext:
    """The :class:`~softgrip_lab.steps.base.StepContext` of a running trial."""

    def __init__(
        self,
        rig: Rig,
        fingers: dict[str, FingerController],
        log: Callable[..., None],
        operator: Operator | None,
    ) -> None:
        self.simulated = rig.config.simulated
        self.Ts_s = rig.config.Ts_s
        self._rig = rig
        self._fingers = fingers
        self._log = log
        self._operator = operator
        self.t = 0.0
        self.reading: Reading | None = None
        self.sample: Sequence[Any] = ()  # this tick's samples.csv row, set by the tick loop

    @property
    def now(self) -> float:
        """Trial time (s) of the current tick."""
        return self.t

    def finger(self, name: str) -> FingerController:
        """The background controller of a finger."""
        return self._fingers[name]

    def bending(self, name: str) -> float:
        """The latest bending measurement (deg), NaN when missing."""
        return self.reading.bending[name] if self.reading else math.nan

    def signal(self, column: str) -> float:
        """This tick's value of a sample column (NaN before the first row)."""
        return float(self.sample[_COLUMN_INDEX[column]]) if self.sample else math.nan

    @property
    def arm(self) -> Arm:
        """The rig's arm."""
        return self._rig.arm

    def log(self, event: str, **data: Any) -> None:
        """Append an event at the current tick time."""
        self._log(event, self.t, **data)

    def prompt(self, message: str) -> OperatorAnswer:
        """Answered at once in simulation; on a real rig the operator answers in a helper thread
        while the loop keeps ticking."""
        if self.simulated:
            return OperatorAnswer(None, message)
        if self._operator is None:
            raise TrialFailed(f"prompt: no operator to confirm {message!r} on a real rig")
        return OperatorAnswer(self._operator, message)


class StepRunner:
    """Walks the protocol's steps, advancing the current one once per tick."""

    def __init__(self, steps: Sequence[Any], ctx: TrialContext) -> None:
        self._steps = steps
        self._ctx = ctx
        self.index = 0
        self._gen: StepRun | None = None

    def advance(self) -> bool:
        """Advance by one tick; non-blocking steps chain within it. True when all are done."""
        while self.index < len(self._steps):
            step = self._steps[self.index]
            tags = step.event_tags() if hasattr(step, "event_tags") else {}
            if getattr(step, "skipped", False):  # its when: is false at this sweep point
                self._ctx.log("step_skipped", index=self.index, kind=step.kind, id=step.id, **tags)
                self.index += 1
                continue
            if self._gen is None:
                self._ctx.log("step_start", index=self.index, kind=step.kind, id=step.id, **tags)
                self._gen = step.run(self._ctx)
            try:
                next(self._gen)
                return False
            except StopIteration:
                self._ctx.log("step_end", index=self.index, kind=step.kind, id=step.id, **tags)
                self._gen = None
                self.index += 1
            except (TrialFailed, DeviceError):
                raise
            except Exception as exc:  # a bug in a step fails its trial, located, not the sweep
                raise TrialFailed(
                    f"steps[{self.index}] ({step.kind}): {type(exc).__name__}: {exc}"
                ) from exc
        return True

    def close(self) -> None:
        """Close the generator of an unfinished step (runs its ``finally`` blocks)."""
        if self._gen is not None:
            self._gen.close()


def sample_row(
    t: float, step: int, outs: Sequence[FingerOutput], m: Reading, obj0: tuple[float, float]
) -> list[Any]:
    """One samples.csv row in :data:`~softgrip_lab.core.columns.SAMPLE_COLUMNS` order."""
    row: list[Any] = [t, step]
    for o in outs:
        row += [o.ref_deg, o.y_deg, o.error_deg, o.duty_pct, o.mode, int(o.contact)]
    w, (ox, oy) = m.wrench, m.obj_mm
    row += [
        w.fx,
        w.fy,
        w.fz,
        math.hypot(w.fx, w.fy),
        m.arm_mm[1],
        ox,
        oy,
        math.hypot(ox - obj0[0], oy - obj0[1]),
    ]
    return row


@dataclass
class TrialOutcome:
    """How a trial ended."""

    status: str
    reason: str | None
    duration_s: float
    timing: dict[str, float | int]


class TickLoop:
    """The tick loop of one trial (its resolved spec) on an assembled rig."""

    def __init__(self, rig: Rig, spec: TrialSpec, writer: TrialSink, operator: Operator | None):
        self.rig = rig
        self.writer = writer
        self.fingers = {f: FingerController(spec.gains, spec.fingers[f]) for f in FINGERS}
        self.ctx = TrialContext(rig, self.fingers, writer.event, operator)
        self.steps = StepRunner(spec.protocol.steps, self.ctx)  # type: ignore[attr-defined]
        self.timing = TickTiming()
        self._modes = dict.fromkeys(FINGERS, "idle")
        self._obj0 = (math.nan, math.nan)
        self.dropouts = DropoutCounter(rig.config.limits.max_dropout_ticks)
        self.limits = LimitChecker(spec.limits)
        self._append_forces = getattr(writer, "append_forces", None)  # forces.csv
        # the twin's truth about contact: a simulated rig only (a real rig has no world)
        self._truth = (
            ContactTruthRecorder(rig.world, self.ctx.log) if rig.world is not None else None
        )
        rig.attach_log(writer.event)

    def _record_events(self, outs: Sequence[FingerOutput]) -> None:
        for f, o in zip(FINGERS, outs):
            if o.contact_now:
                c = self.fingers[f]
                self.ctx.log(
                    "contact",
                    finger=f,
                    y_con_deg=c.y_con,
                    d_con_pct=c.d_con,
                    e_des_deg=c.e_des_deg,
                    mu=c.mu,
                )
            if o.mode != self._modes[f]:
                self.ctx.log("mode", finger=f, **{"from": self._modes[f], "to": o.mode})
                self._modes[f] = o.mode

    def tick(self, k: int) -> bool:
        """One read / update / write / record / advance cycle; True when the steps are done."""
        t = round(k * self.rig.config.Ts_s, 9)  # k*Ts, without float noise in the CSV
        self.ctx.t = t
        m = self.rig.read()
        self.ctx.reading = m
        if k == 0:
            self._obj0 = m.obj_mm
        outs = [
            self.fingers[f].update(None if math.isnan(m.bending[f]) else m.bending[f], t)
            for f in FINGERS
        ]
        duties = {f: o.duty_pct for f, o in zip(FINGERS, outs)}
        self.limits.check_duties(t, duties)
        self.rig.write(duties)
        if self._truth is not None:
            self._truth.record(outs, self.fingers)
        self._record_events(outs)
        self.ctx.sample = sample_row(t, self.steps.index, outs, m, self._obj0)
        self.writer.append(self.ctx.sample)
        if m.forces is not None and self._append_forces is not None:
            self._append_forces(m.forces)
        self.limits.check(t, m)
        self.dropouts.update(t, m.bending)
        return self.steps.advance()

    def run(self) -> float:
        """Tick until the steps are done; returns the trial duration (s)."""
        if self.rig.config.simulated:
            return self._run(realtime=False)
        # device threads (readers, heartbeats) wake within 1 ms instead of Python's 5 ms
        sys.setswitchinterval(0.001)
        with quiet_gc():
            return self._run(realtime=True)

    def _run(self, realtime: bool) -> float:
        Ts = self.rig.config.Ts_s
        clock = self.rig.clock
        k = 0
        clock.start()
        while not self.tick(k):
            k += 1
            if realtime:
                collect_in_slack(k * Ts - clock.now())
            lateness = clock.sleep_until(round(k * Ts, 9))
            if realtime:
                self.timing.lateness_s.append(lateness)
        return k * Ts


def run_trial(
    rig: Rig, spec: TrialSpec, writer: TrialSink, operator: Operator | None = None
) -> TrialOutcome:
    """Run one trial (its resolved spec, on the rig built from it) to its end; failures are
    recorded, interrupts and vent failures re-raised after venting."""
    loop = TickLoop(rig, spec, writer, operator)
    reason: str | None
    status, reason = "aborted", "stopped by an unexpected exit"  # SystemExit and the like
    try:
        loop.run()
        status, reason = "completed", None
    except LimitExceeded as exc:
        status, reason = "aborted", exc.reason
    except TrialFailed as exc:
        status, reason = "failed", exc.reason
    except DeviceError as exc:
        status, reason = "aborted", f"device error: {exc}"
        if isinstance(exc, VentFailed):
            raise
    except (KeyboardInterrupt, RunInterrupted) as exc:
        status, reason = "aborted", str(exc) or "interrupted by the operator (Ctrl-C)"
        raise
    except Exception as exc:  # an engine or driver bug: the trial fails with it, the sweep goes on
        status, reason = "failed", f"{type(exc).__name__}: {exc}"
    finally:
        with deferred_signals():  # an interrupt now waits for the vent and the trial_end event
            loop.steps.close()
            cleanup_error = _close(rig)
            if cleanup_error is not None:  # keep what ended the trial: a vent failure may follow
                reason = str(cleanup_error) if reason is None else f"{reason}; then {cleanup_error}"
                status = "aborted"
            writer.event(
                "trial_end", loop.ctx.t, status=status, reason=reason, dropouts=loop.dropouts.total
            )
    if isinstance(cleanup_error, VentFailed):
        raise cleanup_error
    return TrialOutcome(status, reason, loop.ctx.t, loop.timing.stats(rig.config.Ts_s))


def _close(rig: Rig) -> DeviceError | None:
    """Close the rig (vents first); a failed vent or arm stop is returned, not raised."""
    try:
        rig.close()
    except DeviceError as exc:
        return exc
    return None
