"""The numbers of the report's contact-detection page: the detector scored against the twin's
truth in every completed trial, and its rates against the swept parameter that moves it.

The page exists for a run on the twin (manifest clock ``simulated``) whose protocol arms the
detector and sweeps a ramp slope, a contact threshold ``e_tr_deg``, ``contact_duty_min_pct``
or a start bending (a ramp's ``from_deg``, a ``move_to``'s ``bending_deg``, the ``to_deg`` of a
ramp without detection: a pre-shape). The scores are recomputed from each trial's events and
samples (:mod:`softgrip_lab.data.contact_score`), so trials missing from summary.csv count too.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from typing import Any

import numpy as np
import pandas as pd

from softgrip_lab.control.settings import ControllerGains
from softgrip_lab.core.names import FINGERS
from softgrip_lab.data.contact_score import score_trial
from softgrip_lab.report.view import RunView

#: Fields whose swept value moves the detector, anywhere in the protocol.
DETECTOR_FIELDS = ("slope_deg_s", "e_tr_deg", "contact_duty_min_pct", "from_deg")


def _refs(value: Any) -> set[str]:
    """The parameter names a value refers to with ``${name}``."""
    return (
        set(re.findall(r"\$\{\s*([A-Za-z_][A-Za-z0-9_]*)\s*\}", value))
        if isinstance(value, str)
        else set()
    )


def _walk(node: Any) -> Iterator[tuple[str, Any, dict[str, Any]]]:
    """Every (key, value, mapping) of a parsed YAML document, depth first."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield str(k), v, node
            yield from _walk(v)
    elif isinstance(node, list):
        for v in node:
            yield from _walk(v)


def _moves_detector(key: str, mapping: dict[str, Any]) -> bool:
    """Whether this field of the protocol changes what the detector sees."""
    if key in DETECTOR_FIELDS:
        return True
    if key == "bending_deg" and mapping.get("kind") == "move_to":
        return True  # a pre-shape
    return (
        key == "to_deg" and mapping.get("kind") == "ramp" and mapping.get("detect_contact") is False
    )


def arms_detector(protocol: dict[str, Any] | None) -> bool:
    """Whether a (raw) protocol has a ramp that arms the contact detector."""
    steps = (protocol or {}).get("steps")
    return any(
        isinstance(s, dict)
        and s.get("kind") == "ramp"
        and s.get("detect_contact", True) is not False
        for s in (steps if isinstance(steps, list) else [])
    )


def detection_parameters(view: RunView) -> list[str]:
    """The swept parameters the contact-detection page plots against (none: no page)."""
    if view.manifest.rig.clock != "simulated" or not arms_detector(view.protocol):
        return []
    used: set[str] = set()
    for key, value, mapping in _walk(view.protocol):
        if _moves_detector(key, mapping):
            used |= _refs(value)
    return [p for p in view.swept if p in used]


def _duty_max(view: RunView) -> float:
    rig = view.manifest.rig.controller.duty_max_pct
    return float(rig) if rig is not None else ControllerGains().duty_max_pct


def detection_frame(view: RunView) -> pd.DataFrame:
    """One row per completed trial with data: trial, the swept values, then per finger its
    latency (s), force at detection (N), false detections and missed touches, and whether the
    twin saw it touch or detect at all (``F1_scored``)."""
    rows = []
    for _, r in view.completed.iterrows():
        index = int(r["trial"])
        samples = view.samples(index)
        if samples is None:
            continue
        events = view.events(index)
        row: dict[str, Any] = {"trial": index, **{p: r[p] for p in view.swept}}
        for f, score in score_trial(events, samples, _duty_max(view)).items():
            row.update(score.columns(f))
            touched = any(e.get("event") == "true_contact" and e.get("finger") == f for e in events)
            row[f"{f}_scored"] = bool(score.detections) or touched
        rows.append(row)
    return pd.DataFrame(rows)


def detection_rates(frame: pd.DataFrame, parameter: str) -> pd.DataFrame:
    """Per value of ``parameter`` and finger: trials, the share with a false and with a missed
    contact, the median latency (s) and force at detection (N); fingers never scored are left
    out."""
    out = []
    values = pd.to_numeric(frame[parameter], errors="coerce")
    for f in FINGERS:
        if not frame[f"{f}_scored"].any():
            continue
        for value, group in frame.groupby(values, sort=True):
            latency = group[f"{f}_detect_latency_s"].astype(float).dropna()
            force = group[f"{f}_detect_force_N"].astype(float).dropna()
            out.append(
                {
                    parameter: float(value),
                    "finger": f,
                    "trials": len(group),
                    "false_rate": float((group[f"{f}_false_contacts"] > 0).mean()),
                    "missed_rate": float((group[f"{f}_missed"] > 0).mean()),
                    "latency_s": float(np.median(latency)) if len(latency) else math.nan,
                    "force_N": float(np.median(force)) if len(force) else math.nan,
                }
            )
    return pd.DataFrame(out)
