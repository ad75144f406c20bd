"""Rehearse a protocol on the twin before the real rig: timelines, durations, predicted failures.

The twin runs with the rig's own timing, gains and thresholds, so the timeline is what the real
rig should show; only the devices are replaced by the simulated ones. Unlike a static plan
summary, this follows the protocol's adaptive steps (how long until contact, whether it comes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from softgrip_lab.core.columns import SAMPLE_COLUMNS
from softgrip_lab.data.contact_score import (
    FingerScore,
    detection_warnings,
    protocol_detects,
    score_trial,
)
from softgrip_lab.data.measures import evaluate_measures
from softgrip_lab.data.memory import MemoryTrialWriter
from softgrip_lab.preflight.design_gate import preflight
from softgrip_lab.protocol.loader import LoadedProtocol, TrialPoint
from softgrip_lab.rig.assembly import build_rig
from softgrip_lab.rig.rigfile import RigDevices, RigFile
from softgrip_lab.trial.loop import run_trial
from softgrip_lab.trial.spec import TrialResolver, TrialSpec


@dataclass(frozen=True)
class StepSpan:
    """When one step ran in the rehearsal."""

    index: int
    label: str
    start_s: float
    end_s: float | None


@dataclass
class PointPlan:
    """The rehearsal of one trial of a sweep point: its first repeat of one ``vary:`` draw."""

    values: dict[str, Any]
    status: str
    reason: str | None
    duration_s: float
    steps: list[StepSpan] = field(default_factory=list)
    contacts: list[tuple[str, float]] = field(default_factory=list)
    """Every contact of the rehearsal, (finger, t_s) in time order."""
    measures: dict[str, float] = field(default_factory=dict)
    point: int = 0
    trial: int = 0
    sample: int = 0
    varied: dict[str, float] = field(default_factory=dict)
    """The values the drawn trial ran with, per varied path (empty without ``vary:``)."""
    detection: dict[str, FingerScore] = field(default_factory=dict)
    """The contact detector scored against the twin's truth, per finger (empty when the
    protocol never arms it)."""

    @property
    def detection_columns(self) -> dict[str, float]:
        """The detection-scoring summary columns this trial would get."""
        out: dict[str, float] = {}
        for f, score in self.detection.items():
            out.update(score.columns(f))
        return out

    @property
    def detection_warnings(self) -> list[str]:
        """A sentence per false detection and per missed touch."""
        return [w for f, score in self.detection.items() for w in detection_warnings(f, score)]

    def contact_times(self, finger: str) -> list[float]:
        """When ``finger`` touched, in time order."""
        return [t for f, t in self.contacts if f == finger]


@dataclass
class Plan:
    """A rehearsed protocol: the rehearsed trials, and the whole sweep's trials and duration."""

    protocol: str
    rig: str
    repeats: int
    points: list[PointPlan]
    prompts_per_trial: int
    samples: int = 1
    n_points: int = 1
    warnings: list[str] = field(default_factory=list)

    @property
    def n_trials(self) -> int:
        """Trials in the whole sweep: points x vary samples x repeats."""
        return self.n_points * self.samples * self.repeats

    @property
    def draws(self) -> list[int]:
        """The ``vary:`` samples rehearsed at each point (``[0]`` without a ``vary:`` section)."""
        return sorted({p.sample for p in self.points})

    @property
    def total_s(self) -> float:
        """Expected machine time of the whole sweep: at each point, the mean of its rehearsed
        trials times its samples x repeats."""
        by_point: dict[int, list[float]] = {}
        for p in self.points:
            by_point.setdefault(p.point, []).append(p.duration_s)
        per_point = self.samples * self.repeats
        return sum(per_point * sum(d) / len(d) for d in by_point.values())

    @property
    def detection_problems(self) -> list[PointPlan]:
        """The rehearsed trials with a false or a missed contact."""
        return [p for p in self.points if p.detection_warnings]

    @property
    def failures(self) -> list[PointPlan]:
        """The rehearsed trials that did not complete."""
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


def rehearse_trial(spec: TrialSpec) -> PointPlan:
    """Run one trial (resolved on the twin) on the twin, in memory, as the run would: its
    draws and its seed."""
    tp, protocol = spec.point, spec.protocol
    writer = MemoryTrialWriter(SAMPLE_COLUMNS)
    rig = build_rig(spec.rig, protocol.object, spec.seed)
    outcome = run_trial(rig, spec, writer)
    contacts = [(e["finger"], e["t_s"]) for e in writer.events if e["event"] == "contact"]
    measures = evaluate_measures(
        protocol.measures,
        writer.samples(),
        writer.events,
        protocol.steps,  # type: ignore[attr-defined]
        spec.gains.d_bias_pct,
        writer.forces(),
        params=spec.parameters,
    )
    detection = (
        score_trial(writer.events, writer.samples(), spec.gains.duty_max_pct)
        if protocol_detects(protocol.steps)  # type: ignore[attr-defined]
        else {}
    )
    return PointPlan(
        tp.values,
        outcome.status,
        outcome.reason,
        outcome.duration_s,
        _spans(writer.events),
        contacts,
        measures,
        tp.point,
        tp.index,
        tp.sample,
        dict(spec.varied) if tp.varied else {},
        detection,
    )


def rehearsed_samples(samples: int, draws: int) -> list[int]:
    """``draws`` of the ``samples`` draws per point, evenly spread, the first always among them."""
    return sorted({round(x) for x in np.linspace(0, samples - 1, max(1, min(draws, samples)))})


def rehearsed_trials(loaded: LoadedProtocol, seed: int, draws: int = 1) -> list[TrialPoint]:
    """The trials a plan rehearses: at every point, the first repeat of the chosen draws."""
    vary, per_point = loaded.model.vary, loaded.samples * loaded.repeats
    out = []
    for p, values in enumerate(loaded.points()):
        for s in rehearsed_samples(loaded.samples, draws):
            varied = vary.draw(p, s, seed) if vary else {}
            out.append(TrialPoint(p * per_point + s * loaded.repeats, p, 0, values, varied, s))
    return out


def plan_protocol(
    loaded: LoadedProtocol, rig: RigFile, seed: int = 0, rig_path: str = "<rig>", draws: int = 1
) -> Plan:
    """Check the protocol as a run would (same gates), then rehearse ``draws`` trials per sweep
    point on the rig's twin. Raises ValidationFailed or ConfigError where the run would."""
    warnings = preflight(loaded, rig, rig_path)
    resolve = TrialResolver(loaded, twin_of(rig), seed)
    points = [rehearse_trial(resolve(tp)) for tp in rehearsed_trials(loaded, seed, draws)]
    prompts = sum(s.kind == "prompt" for s in loaded.model.steps)  # type: ignore[attr-defined]
    return Plan(
        loaded.name,
        rig.name,
        loaded.repeats,
        points,
        prompts,
        loaded.samples,
        len(loaded.points()),
        warnings,
    )


def hms(seconds: float) -> str:
    """``3725.0`` -> ``1:02:05``."""
    if math.isnan(seconds):
        return "?"
    s = round(seconds)
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"
