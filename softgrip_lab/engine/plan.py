"""Rehearse a protocol on the twin before the real rig: timelines, durations, predicted failures.

The twin runs with the rig's own timing, gains and thresholds, so the timeline is what the real
rig should show; only the devices are replaced by the simulated ones. Unlike a static plan
summary, this follows the protocol's adaptive steps (how long until contact, whether it comes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from softgrip_lab.data.columns import SAMPLE_COLUMNS
from softgrip_lab.data.measures import evaluate_measures
from softgrip_lab.data.memory import MemoryTrialWriter
from softgrip_lab.engine.execute import trial_seed
from softgrip_lab.engine.rig import build_rig
from softgrip_lab.engine.rigfile import RigDevices, RigFile
from softgrip_lab.engine.trial import gains_for, run_trial
from softgrip_lab.protocol.loader import LoadedProtocol


@dataclass(frozen=True)
class StepSpan:
    """When one step ran in the rehearsal."""

    index: int
    label: str
    start_s: float
    end_s: float | None


@dataclass
class PointPlan:
    """The rehearsal of one sweep point (its first repeat)."""

    values: dict[str, Any]
    status: str
    reason: str | None
    duration_s: float
    steps: list[StepSpan] = field(default_factory=list)
    contacts: dict[str, float] = field(default_factory=dict)
    measures: dict[str, float] = field(default_factory=dict)


@dataclass
class Plan:
    """A rehearsed protocol: one plan per sweep point, and the whole sweep's expected duration."""

    protocol: str
    rig: str
    repeats: int
    points: list[PointPlan]
    prompts_per_trial: int

    @property
    def n_trials(self) -> int:
        """Trials in the whole sweep."""
        return self.repeats * len(self.points)

    @property
    def total_s(self) -> float:
        """Expected machine time of the whole sweep (each point's rehearsal x its repeats)."""
        return self.repeats * sum(p.duration_s for p in self.points)

    @property
    def failures(self) -> list[PointPlan]:
        """The points whose rehearsal did not complete."""
        return [p for p in self.points if p.status != "completed"]


def twin_of(rig: RigFile) -> RigFile:
    """The rig with every device simulated and simulated time: same Ts, gains, limits, params."""
    return rig.model_copy(update={"devices": RigDevices(), "clock": "simulated"})


def _spans(events: list[dict[str, Any]]) -> list[StepSpan]:
    starts = {e["index"]: e for e in events if e["event"] == "step_start"}
    ends = {e["index"]: e["t_s"] for e in events if e["event"] == "step_end"}
    def label(e: dict[str, Any]) -> str:
        return f"{e['kind']} ({e['id']})" if e.get("id") else str(e["kind"])

    return [StepSpan(i, label(e), e["t_s"], ends.get(i)) for i, e in sorted(starts.items())]


def rehearse_point(loaded: LoadedProtocol, twin: RigFile, point: int, values: dict[str, Any],
                   seed: int) -> PointPlan:
    """Run the first repeat of one sweep point on the twin, in memory."""
    protocol = loaded.resolve(values)
    writer = MemoryTrialWriter(SAMPLE_COLUMNS)
    # the nominal twin (no vary: draws), with the seed of the point's first trial
    rig = build_rig(twin, protocol.object, trial_seed(seed, point * loaded.samples * loaded.repeats))
    outcome = run_trial(rig, protocol, writer)
    contacts = {e["finger"]: e["t_s"] for e in writer.events if e["event"] == "contact"}
    measures = evaluate_measures(protocol.measures, writer.samples(), writer.events,
                                 protocol.steps,  # type: ignore[attr-defined]
                                 gains_for(twin, protocol).d_bias_pct, writer.forces())
    return PointPlan(values, outcome.status, outcome.reason, outcome.duration_s,
                     _spans(writer.events), contacts, measures)


def plan_protocol(loaded: LoadedProtocol, rig: RigFile, seed: int = 0) -> Plan:
    """Rehearse every sweep point of a protocol on the rig's twin."""
    twin = twin_of(rig)
    points = [rehearse_point(loaded, twin, p, values, seed)
              for p, values in enumerate(loaded.points())]
    prompts = sum(1 for s in loaded.model.steps if s.kind == "prompt")  # type: ignore[attr-defined]
    return Plan(loaded.name, rig.name, loaded.repeats, points, prompts)


def hms(seconds: float) -> str:
    """``3725.0`` -> ``1:02:05``."""
    if math.isnan(seconds):
        return "?"
    s = round(seconds)
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"
