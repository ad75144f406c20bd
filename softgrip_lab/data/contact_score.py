"""Contact detection scored against the twin's truth (a simulated rig's events only).

The twin writes ``true_contact`` / ``true_release`` / ``detection_truth`` events
(:mod:`softgrip_lab.trial.contact_truth`); the controller writes ``contact`` at each detection.
Per finger, a trial's detections and touches are scored:

* a detection while the finger does not touch the object is **false**;
* a detection during a touch has a **latency** (detected minus touched, s), a bending (the
  measured bending that fired it, deg) and a force (the true normal force then, N);
* a touch that the detector watched (armed at its onset, or that it detected at all) is
  **missed** when no detection came before the duty first saturated, the touch ended or the
  trial ended (a ``wait_for_contact`` timeout ends it). A detection after the duty saturated
  still gives its latency and force: how far the finger pushed before it noticed.

The summary gets, per finger, the latency and force of its first detection (a false one: no
latency, 0 N), the number of false detections and of missed touches.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import pandas as pd

from softgrip_lab.core.names import FINGERS

DETECT_FIELDS: tuple[str, ...] = ("detect_latency_s", "detect_force_N", "false_contacts", "missed")
"""The summary columns per finger, after the finger's name (``F1_detect_latency_s``...)."""

_EPS = 1e-9


def detection_columns() -> list[str]:
    """The detection-scoring columns of summary.csv, F1's then F2's."""
    return [f"{f}_{name}" for f in FINGERS for name in DETECT_FIELDS]


def protocol_detects(steps: Iterable[Any]) -> bool:
    """True when a step arms the contact detector (a ``ramp`` with ``detect_contact``)."""
    return any(
        getattr(s, "kind", None) == "ramp" and getattr(s, "detect_contact", False) for s in steps
    )


def scores_detection(simulated: bool, steps: Iterable[Any]) -> bool:
    """Whether a trial gets the detection columns: a simulated rig (the twin knows the truth)
    running a protocol that arms the detector (without one, nothing can be false or missed)."""
    return simulated and protocol_detects(steps)


@dataclass(frozen=True)
class Touch:
    """One true contact of a finger: from ``on_s`` until ``off_s`` (None: to the trial's end)."""

    on_s: float
    off_s: float | None = None
    armed: bool = True


@dataclass(frozen=True)
class Detection:
    """One firing of the detector: when, the bending that fired it (deg), the true force (N)."""

    t_s: float
    bending_deg: float = math.nan
    force_N: float = math.nan


@dataclass(frozen=True)
class ScoredDetection:
    """A detection with its verdict: false, or the touch it found and how late."""

    detection: Detection
    false: bool
    latency_s: float = math.nan
    late: bool = False  # after the duty saturated (its touch counts as missed)
    touch: Touch | None = None  # the touch it found (None: a false detection)


@dataclass(frozen=True)
class FingerScore:
    """One finger's trial: every detection scored, and the missed touches counted."""

    detections: tuple[ScoredDetection, ...] = ()
    missed_touches: tuple[Touch, ...] = ()

    @property
    def missed(self) -> int:
        """Watched touches with no detection before the duty saturated."""
        return len(self.missed_touches)

    @property
    def false_contacts(self) -> int:
        """Detections with no true contact at their tick."""
        return sum(d.false for d in self.detections)

    @property
    def first(self) -> ScoredDetection | None:
        """The finger's first detection, None when it never fired."""
        return self.detections[0] if self.detections else None

    def columns(self, finger: str) -> dict[str, float]:
        """This finger's summary columns (NaN: nothing to report); times and forces to six
        decimals like the other measures, the counts as integers."""
        first = self.first
        return {
            f"{finger}_detect_latency_s": round(first.latency_s, 6) if first else math.nan,
            f"{finger}_detect_force_N": round(first.detection.force_N, 6) if first else math.nan,
            f"{finger}_false_contacts": self.false_contacts,
            f"{finger}_missed": self.missed,
        }


def _touch_of(touches: Sequence[Touch], t: float) -> Touch | None:
    """The touch going on at time ``t`` (s), if any."""
    for touch in touches:
        if touch.on_s <= t + _EPS and (touch.off_s is None or t < touch.off_s - _EPS):
            return touch
    return None


def score_finger(
    touches: Sequence[Touch],
    detections: Sequence[Detection],
    saturated_s: Sequence[float],
) -> FingerScore:
    """Score one finger: its touches, its detections and the ticks its duty was saturated (s,
    in time order); see the module docstring for the rules."""
    scored, found = [], set()
    for d in sorted(detections, key=lambda d: d.t_s):
        touch = _touch_of(touches, d.t_s)
        if touch is None:
            scored.append(ScoredDetection(d, True))
            continue
        late = d.t_s >= _saturation(touch, saturated_s) - _EPS
        latency = round(d.t_s - touch.on_s, 9)  # the ticks are k Ts to 9 decimals
        scored.append(ScoredDetection(d, False, latency, late, touch))
        if not late:
            found.add(touch)
    detected = {_touch_of(touches, d.t_s) for d in detections}
    missed = tuple(t for t in touches if (t.armed or t in detected) and t not in found)
    return FingerScore(tuple(scored), missed)


def _saturation(touch: Touch, saturated_s: Sequence[float]) -> float:
    """The first tick (s) of the touch at which the duty was at its limit (inf: none)."""
    return next((t for t in saturated_s if t >= touch.on_s - _EPS), math.inf)


def score_trial(
    events: Sequence[Mapping[str, Any]], samples: pd.DataFrame, duty_max_pct: float
) -> dict[str, FingerScore]:
    """Score each finger of a simulated trial from its events.jsonl and samples.csv."""
    return {
        f: score_finger(
            _touches(events, f),
            _detections(events, f),
            _saturated(samples, f, duty_max_pct),
        )
        for f in FINGERS
    }


def detection_measures(
    events: Sequence[Mapping[str, Any]], samples: pd.DataFrame, duty_max_pct: float
) -> dict[str, float]:
    """The detection-scoring summary columns of one simulated trial."""
    out: dict[str, float] = {}
    for f, score in score_trial(events, samples, duty_max_pct).items():
        out.update(score.columns(f))
    return out


def _touches(events: Sequence[Mapping[str, Any]], finger: str) -> list[Touch]:
    """The finger's touches from its ``true_contact`` and ``true_release`` events."""
    touches: list[Touch] = []
    on: tuple[float, bool] | None = None
    for e in events:
        if e.get("finger") != finger:
            continue
        if e.get("event") == "true_contact":
            on = (float(e["t_s"]), bool(e.get("armed", True)))
        elif e.get("event") == "true_release" and on is not None:
            touches.append(Touch(on[0], float(e["t_s"]), on[1]))
            on = None
    if on is not None:
        touches.append(Touch(on[0], None, on[1]))
    return touches


def _detections(events: Sequence[Mapping[str, Any]], finger: str) -> list[Detection]:
    """The finger's ``contact`` events, with the true force of the same tick."""
    force = {
        float(e["t_s"]): float(e.get("normal_N", math.nan))
        for e in events
        if e.get("event") == "detection_truth" and e.get("finger") == finger
    }
    return [
        Detection(
            float(e["t_s"]),
            float(e.get("y_con_deg", math.nan)),
            force.get(float(e["t_s"]), math.nan),
        )
        for e in events
        if e.get("event") == "contact" and e.get("finger") == finger
    ]


def _saturated(samples: pd.DataFrame, finger: str, duty_max_pct: float) -> list[float]:
    """The ticks (s) at which the finger's duty was at its upper limit."""
    col = f"{finger}_duty_pct"
    if col not in samples or not len(samples):
        return []
    duty = pd.to_numeric(samples[col], errors="coerce")
    t = pd.to_numeric(samples["t_s"], errors="coerce")
    return [float(v) for v in t[duty >= duty_max_pct - _EPS]]


def detection_warnings(finger: str, score: FingerScore) -> list[str]:
    """One sentence per false detection and per missed touch of a finger, with where and when."""
    out = [
        f"{finger}: false contact at {d.detection.t_s:.1f} s: the detector fired at "
        f"{d.detection.bending_deg:.1f} deg with nothing touched"
        for d in score.detections
        if d.false
    ]
    for touch in score.missed_touches:
        late = [d.detection for d in score.detections if d.touch == touch]
        then = (
            f"the detector fired only once the duty had saturated, at {late[0].t_s:.1f} s, "
            f"{late[0].bending_deg:.1f} deg and {late[0].force_N:.3g} N pushed into the object"
            if late
            else "the detector never fired during it"
        )
        out.append(f"{finger}: missed contact: touched at {touch.on_s:.1f} s, {then}")
    return out
