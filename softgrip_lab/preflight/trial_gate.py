"""Whole-trial limits known before the run, at every sweep point: the arm's travel summed over a
trial's pulls against ``max_arm_travel_mm``, and the least time its steps take against
``max_trial_s``. One step at a time may be within its limit while the trial as a whole cannot be
(two 20 mm pulls under a 30 mm travel limit): such a trial would only be aborted when it runs.

The steps' values are looked up per distinct resolution (each step validated once per value of
the swept parameters it references, as the loader does); the points visited are the products of
the values of the parameters those steps and the limits reference, and only when the largest
values could go beyond the smallest limit at all.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from softgrip_lab.core.errors import Problem
from softgrip_lab.protocol.limits import ProtocolLimits
from softgrip_lab.protocol.loader import LoadedProtocol
from softgrip_lab.protocol.points import references, shown
from softgrip_lab.rig.rigfile import RigLimits

TIMED = frozenset({"wait", "prbs", "hold", "triangle", "pull"})
"""The step kinds that move the arm or block for a time known before the run."""
AXES = {
    "+X": (1, 0, 0),
    "-X": (-1, 0, 0),
    "+Y": (0, 1, 0),
    "-Y": (0, -1, 0),
    "+Z": (0, 0, 1),
    "-Z": (0, 0, -1),
}


def min_duration_s(step: Any) -> float:
    """The least trial time step ``step`` blocks for (s): 0 for the steps that may end at once."""
    kind = step.kind
    if kind in ("wait", "prbs"):
        return float(step.duration_s)
    if kind == "hold":
        return float(step.duration_s or 0.0)
    if kind == "triangle":
        return float(step.delay_s + step.period_s * step.cycles) if step.wait else 0.0
    if kind == "pull":
        return float(step.distance_mm / step.speed_mm_s)
    return 0.0


@dataclass
class _Table:
    """One part's distinct resolutions, by the values of the swept names it references."""

    refs: tuple[str, ...]
    by_key: dict[tuple, Any]

    def at(self, point: Mapping[str, Any]) -> Any:
        """The part resolved at ``point`` (None where it does not validate)."""
        return self.by_key.get(tuple((type(point[n]), point[n]) for n in self.refs))


def _table(loaded: LoadedProtocol, loc: tuple[str | int, ...], raw: Any) -> _Table:
    refs = tuple(n for n in loaded.grid if n in references(raw))
    return _Table(
        refs, {tuple((type(c[n]), c[n]) for n in refs): value for c, value in loaded.variants(loc)}
    )


def _points(loaded: LoadedProtocol, tables: Sequence[_Table]) -> Iterator[dict[str, Any]]:
    names = [n for n in loaded.grid if any(n in t.refs for t in tables)]
    yield from loaded.space.combos(names)  # the points' combinations: zipped values not crossed


def _limit(limits: ProtocolLimits | None, rig: RigLimits, key: str) -> float:
    own = getattr(limits, key) if limits is not None else None
    return min(getattr(rig, key), own if own is not None else math.inf)


def _travel(steps: Mapping[int, Any], limit: float) -> tuple[int, float] | None:
    """(the pull after which the arm is beyond ``limit`` from its start, how far), when no
    single pull asks for more than the limit (the per-step check says so)."""
    position = (0.0, 0.0, 0.0)
    for i, step in steps.items():
        if step.kind != "pull" or step.distance_mm > limit:
            if step.kind == "pull":
                return None
            continue
        position = tuple(p + a * step.distance_mm for p, a in zip(position, AXES[step.axis]))
        if math.hypot(*position) > limit + 1e-9:
            return i, math.hypot(*position)
    return None


def _duration(steps: Mapping[int, Any], limit: float) -> tuple[int, float] | None:
    """(the step by whose end the steps take more than ``limit``, their least time)."""
    total = 0.0
    for i, step in steps.items():
        total += min_duration_s(step)
        if total > limit + 1e-9:
            return i, total
    return None


TEXT = {
    "max_arm_travel_mm": "after this pull the arm is {value:g} mm from where the trial "
    "started, beyond the limit of {limit:g} mm",
    "max_trial_s": "the steps up to its end take at least {value:g} s, beyond the limit of "
    "{limit:g} s",
}
CHECKS = {"max_arm_travel_mm": _travel, "max_trial_s": _duration}


def _message(
    loaded: LoadedProtocol,
    key: str,
    hit: tuple[int, float],
    kind: str,
    limit: float,
    point: Mapping[str, Any],
) -> Problem:
    i, value = hit
    line, col = loaded.doc.locate(("steps", i))
    at = f" (at {shown(point)})" if point else ""
    return Problem(
        loaded.path,
        line,
        col,
        f"steps[{i}] ({kind}): {TEXT[key].format(value=value, limit=limit)} (limits.{key}){at}",
    )


def _could(tables: Mapping[int, _Table], limits: _Table, rig: RigLimits) -> list[str]:
    """The checks some point could fail: the largest travel (every pull's longest distance
    added up) or least time beyond the smallest limit."""
    lows = {
        key: min([_limit(v, rig, key) for v in limits.by_key.values()] or [getattr(rig, key)])
        for key in CHECKS
    }
    pulls = [
        max(s.distance_mm for s in t.by_key.values())
        for t in tables.values()
        if next(iter(t.by_key.values())).kind == "pull"
    ]
    time = sum(max(map(min_duration_s, t.by_key.values())) for t in tables.values())
    return [
        key
        for key, top in (
            ("max_arm_travel_mm", sum(pulls) if len(pulls) > 1 else 0.0),
            ("max_trial_s", time),
        )
        if top > lows[key] + 1e-9
    ]


def trial_problems(loaded: LoadedProtocol, rig: RigLimits) -> list[Problem]:
    """The first sweep point at which a trial's pulls add up to more travel than allowed, and
    the first at which its steps need more time than allowed (each once)."""
    raw = loaded.doc.data.get("steps")
    if not isinstance(raw, list):
        return []
    tables = {
        i: _table(loaded, ("steps", i), r)
        for i, r in enumerate(raw)
        if isinstance(r, dict) and isinstance(r.get("kind"), str) and r["kind"] in TIMED
    }
    if any(not t.by_key for t in tables.values()):
        return []  # a step valid nowhere: the loader reports it
    limits = _table(loaded, ("limits",), loaded.doc.data.get("limits"))
    todo = _could(tables, limits, rig)
    found: dict[str, Problem] = {}
    for point in _points(loaded, [*tables.values(), limits]) if todo else ():
        steps = {i: t.at(point) for i, t in tables.items()}
        if any(s is None for s in steps.values()):
            continue
        own = limits.at(point) if limits.by_key else None
        for key in todo:
            limit = _limit(own, rig, key)
            hit = None if key in found else CHECKS[key](steps, limit)
            if hit is not None:
                found[key] = _message(loaded, key, hit, steps[hit[0]].kind, limit, point)
        if len(found) == len(todo):
            break
    return list(found.values())
