"""A ``wait_until`` that could only end by its timeout: a condition beyond a limit the rig
aborts the trial at (a force above ``max_force_N``, a bending above ``max_bending_deg``, a duty
above ``max_duty_pct``, a trial time past ``max_trial_s``), at any sweep point.

The check is on the safe side: a step is refused only when its bound is at or beyond the
loosest effective limit over the sweep, so that no point where it could hold is refused.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

from softgrip_lab.core.errors import Problem
from softgrip_lab.protocol.limits import ProtocolLimits
from softgrip_lab.protocol.loader import LoadedProtocol
from softgrip_lab.protocol.points import shown
from softgrip_lab.rig.rigfile import RigLimits

#: a column -> the limit its value cannot go beyond (in magnitude, for the force components)
LIMITED = {
    **dict.fromkeys(("F1_y_deg", "F2_y_deg"), "max_bending_deg"),
    **dict.fromkeys(("Fx_N", "Fy_N", "Fz_N", "F_N"), "max_force_N"),
    **dict.fromkeys(("F1_duty_pct", "F2_duty_pct"), "max_duty_pct"),
    "t_s": "max_trial_s",
}
SIGNED = frozenset({"Fx_N", "Fy_N", "Fz_N"})
"""Columns that may go as far below zero as above it (force components)."""
UNITS = {
    name: f.json_schema_extra["unit"]  # type: ignore[index]
    for name, f in ProtocolLimits.model_fields.items()
}


def _loosest(
    variants: list[tuple[dict[str, Any], ProtocolLimits]], rig: RigLimits, key: str
) -> float:
    """The largest effective limit ``key`` over the protocol's limit variants."""
    own = [getattr(limits, key) for _, limits in variants]
    return max(min(getattr(rig, key), v if v is not None else math.inf) for v in own)


def _never(step: Any, limit: float) -> tuple[str, float] | None:
    """(the field, its value) when the step's condition cannot hold within ``limit``."""
    if step.above is not None and step.above >= limit:
        return "above", step.above
    if step.below is not None and step.signal in SIGNED and step.below <= -limit:
        return "below", step.below
    return None


def wait_problems(
    loaded: LoadedProtocol,
    i: int,
    variants: list[tuple[dict[str, Any], ProtocolLimits]],
    rig: RigLimits,
) -> Iterator[Problem]:
    """The first resolution of step ``i`` (a ``wait_until``) whose condition the limits forbid."""
    raw = loaded.doc.data["steps"][i]
    if not isinstance(raw, dict) or raw.get("kind") != "wait_until":
        return
    for combo, step in loaded.variants(("steps", i)):
        key = LIMITED.get(getattr(step, "signal", ""))
        if key is None:
            continue
        limit = _loosest(variants, rig, key)
        hit = _never(step, limit)
        if hit is None:
            continue
        name, value = hit
        line, col = loaded.doc.locate(("steps", i, name))
        at = f" (at {shown(combo)})" if combo else ""
        yield Problem(
            loaded.path,
            line,
            col,
            f"steps[{i}] (wait_until): {name} = {value:g} {UNITS[key]} on {step.signal} can "
            f"never hold: the trial is aborted beyond {limit:g} {UNITS[key]} "
            f"(limits.{key}){at}",
        )
        return
