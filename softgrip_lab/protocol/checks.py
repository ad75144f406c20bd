"""Checks across fields that one model cannot see: names that must refer to something.

They read the raw YAML data, not the validated model, so that a protocol with a bad field
still gets its cross-reference problems reported in the same pass.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from typing import Any

from softgrip_lab.core.columns import NUMERIC_COLUMNS
from softgrip_lab.core.errors import Problem
from softgrip_lab.core.names import did_you_mean
from softgrip_lab.protocol.derived import derived_problems
from softgrip_lab.protocol.events import event_label
from softgrip_lab.protocol.expectations import expect_problems
from softgrip_lab.protocol.measure_checks import (
    bound_label,
    event_filter_problems,
    reduce_problems,
    reduction_of,
)
from softgrip_lab.protocol.source import SourceDoc


def _dict(value: Any) -> Mapping[str, Any]:
    return value if isinstance(value, dict) else {}


def _list(value: Any) -> list[Any]:
    return value if isinstance(value, list) else []


def _sweep_problems(data: Mapping[str, Any], doc: SourceDoc) -> Iterator[Problem]:
    declared = _dict(data.get("parameters"))
    for name, spec in _dict(_dict(data.get("sweep")).get("grid")).items():
        loc = ("sweep", "grid", name)
        if name not in declared:
            hint = did_you_mean(name, declared) or "; declare it under parameters:"
            yield doc.problem(
                loc, f"sweep.grid: '{name}' is not a declared parameter{hint}", key=True
            )
        elif isinstance(spec, list) and not spec:
            yield doc.problem(loc, f"sweep.grid.{name}: the list of values is empty")


def _step_names(data: Mapping[str, Any]) -> set[str]:
    names = set()
    for step in _list(data.get("steps")):
        for key in ("id", "kind"):
            if isinstance(_dict(step).get(key), str):
                names.add(step[key])
    return names


def _step_ref(bound: Mapping[str, Any]) -> Any:
    """The step id a bound names: ``{step: grasp, cycle: 1}`` is ``grasp.1``."""
    step, cycle = bound.get("step"), bound.get("cycle")
    if isinstance(step, str) and isinstance(cycle, int) and not isinstance(cycle, bool):
        return f"{step}.{cycle}"
    return step


def _bound_problems(bound: Any, loc: tuple, data: Mapping[str, Any], doc: SourceDoc):
    if not isinstance(bound, dict):
        return
    where = ".".join(str(p) for p in loc)
    given = [n for n in ("step", "event", "t_s") if bound.get(n) is not None]
    if len(given) != 1:
        yield doc.problem(loc, f"{where}: give exactly one of step, event, t_s (got {len(given)})")
        return
    step = _step_ref(bound)
    names = _step_names(data)
    if isinstance(step, str) and step not in names:
        hint = (
            f"; it is in a repeat: block: name a cycle, e.g. {{step: {step}, cycle: 0}}"
            if f"{step}.0" in names
            else did_you_mean(step, names)
        )
        yield doc.problem((*loc, "step"), f"{where}: no step with id or kind '{step}'{hint}")
    if bound.get("cycle") is not None and bound.get("step") is None:
        yield doc.problem((*loc, "cycle"), f"{where}: cycle is used only with step:")
    if bound.get("event") == "contact" and bound.get("finger") is None:
        yield doc.problem(loc, f"{where}: event: contact needs finger: F1 or F2")
    yield from event_filter_problems(bound, loc, doc)


def _measure_problems(name: str, m: Any, data: Mapping[str, Any], doc: SourceDoc):
    if not isinstance(m, dict):
        return
    loc = ("measures", name)
    signal = m.get("signal")
    if isinstance(signal, str) and signal not in NUMERIC_COLUMNS:
        hint = did_you_mean(signal, NUMERIC_COLUMNS) or "; see `sglab steps` for the columns"
        yield doc.problem((*loc, "signal"), f"measures.{name}: unknown signal '{signal}'{hint}")
    yield from reduce_problems(name, m, doc)
    if m.get("q") is not None and m.get("reduce") != "percentile":
        yield doc.problem(
            (*loc, "q"),
            f"measures.{name}: q = {m['q']} is used only with reduce: "
            f"percentile, not with reduce: {reduction_of(m)}; remove q or use "
            "reduce: percentile",
        )
    for key in ("from", "to"):
        yield from _bound_problems(m.get(key), (*loc, key), data, doc)
    why = _reversed(m.get("from"), m.get("to")) or _steps_reversed(
        m.get("from"), m.get("to"), _list(data.get("steps"))
    )
    if why is not None:
        yield doc.problem(
            (*loc, "to"), f"measures.{name}: the window is {why}; it would hold no samples"
        )


def _number(value: Any, default: float) -> float | None:
    """A bound's numeric field, ``default`` when absent, None when not a plain number."""
    if value is None:
        return default
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _anchor(bound: Any) -> tuple | None:
    """What a window bound is measured from (a fixed time, a step edge, an event), or None."""
    if not isinstance(bound, dict):
        return None
    if bound.get("t_s") is not None:
        return ("t_s",)
    if bound.get("step") is not None:
        return ("step", _step_ref(bound), bound.get("edge", "start"))
    if bound.get("event") is not None:
        return ("event", bound_label(bound))
    return None


def _shift(offset: float) -> str:
    return f" {offset:+g} s" if offset else ""


def _reversed(start: Any, end: Any) -> str | None:
    """Why a window whose bounds can be compared before the run ends before it starts (two
    fixed times; one step edge, one contact, or a step's end then its start, with offsets)."""
    a, b = _anchor(start), _anchor(end)
    if a is None or b is None:
        return None
    lo = _number(start.get("offset_s"), 0.0)
    hi = _number(end.get("offset_s"), 0.0)
    if lo is None or hi is None:
        return None
    if a == b == ("t_s",):
        t0, t1 = _number(start["t_s"], 0.0), _number(end["t_s"], 0.0)
        if t0 is None or t1 is None:
            return None
        lo, hi = lo + t0, hi + t1
        return f"reversed: from t = {lo:g} s to t = {hi:g} s" if hi < lo else None
    same_step = a[0] == b[0] == "step" and a[1] == b[1]
    if a == b or (same_step and a[2] == "end" and b[2] == "start"):
        first, second = (a[1:], b[1:]) if a[0] == "step" else (a[:0:-1], b[:0:-1])
        edges = (
            f"from {' '.join(map(str, first))}{_shift(lo)} to "
            f"{' '.join(map(str, second))}{_shift(hi)}"
        )
        if hi < lo:  # the end edge of a step is never before its start
            return f"reversed: {edges}"
    return None


def _edge(bound: Any, steps: list[Any]) -> tuple[int, int] | None:
    """(step index, 0 for its start or 1 for its end) of a step-edge bound, as the run resolves
    it (the step with that id, else the first of that kind); None for other bounds."""
    anchor = _anchor(bound)
    if anchor is None or anchor[0] != "step":
        return None
    for key in ("id", "kind"):
        for i, step in enumerate(steps):
            if _dict(step).get(key) == anchor[1]:
                return i, int(anchor[2] == "end")
    return None


def _lasts(step: Any) -> bool:
    """Whether a step surely takes time: a wait or hold of a positive duration, or a pull."""
    step = _dict(step)
    duration = _number(step.get("duration_s"), 0.0)
    return step.get("kind") == "pull" or (
        step.get("kind") in ("wait", "hold") and duration is not None and duration > 0
    )


def _steps_reversed(start: Any, end: Any, steps: list[Any]) -> str | None:
    """Why a window from one step's edge to an edge of an earlier step is reversed: steps run
    in order, so it ends before it starts by the offsets, or by a step between that lasts."""
    a, b = _edge(start, steps), _edge(end, steps)
    lo, hi = _number(_dict(start).get("offset_s"), 0.0), _number(_dict(end).get("offset_s"), 0.0)
    if a is None or b is None or lo is None or hi is None or b >= a:
        return None
    between = [k for k in range(len(steps)) if (k, 0) >= b and (k, 1) <= a]
    if hi < lo or (hi == lo and any(_lasts(steps[k]) for k in between)):
        edge = ("start", "end")
        return (
            f"reversed: from steps[{a[0]}] {edge[a[1]]}{_shift(lo)} to the earlier "
            f"steps[{b[0]}] {edge[b[1]]}{_shift(hi)}"
        )
    return None


def _step_id_problems(data: Mapping[str, Any], doc: SourceDoc) -> Iterator[Problem]:
    seen: dict[str, int] = {}
    for i, step in enumerate(_list(data.get("steps"))):
        sid = _dict(step).get("id")
        if not isinstance(sid, str):
            continue
        if sid in seen:
            msg = f"steps[{i}]: id '{sid}' is already used by steps[{seen[sid]}]"
            yield doc.problem(("steps", i, "id"), msg)
        seen.setdefault(sid, i)


def semantic_problems(doc: SourceDoc) -> list[Problem]:
    """Every cross-reference problem of a protocol's raw data."""
    data = doc.data
    problems = [*_sweep_problems(data, doc), *_step_id_problems(data, doc)]
    for name, m in _dict(data.get("measures")).items():
        problems.extend(_measure_problems(name, m, data, doc))
    return [*problems, *derived_problems(doc), *expect_problems(doc)]


def _bound_text(bound: Any, default: str) -> str:
    if bound is None:
        return default
    at = (
        f"t = {bound.t_s:g} s"
        if bound.t_s is not None
        else f"step '{bound.step}{'' if bound.cycle is None else f'.{bound.cycle}'}' {bound.edge}"
        if bound.step is not None
        else event_label(bound.event, bound.finger, bound.to, bound.nth)
    )
    return at + (f" {bound.offset_s:+g} s" if bound.offset_s else "")


def window_warning(m: Any, lo: float, hi: float, count: int) -> str | None:
    """Why a measure's window (bounds ``lo``..``hi`` s in this trial, ``count`` samples in it)
    gives no value, or None when it holds samples: what ``measure_warning`` events say."""
    start, end = _bound_text(m.start, "trial start"), _bound_text(m.end, "trial end")
    if math.isnan(lo) or math.isnan(hi):
        missing = start if math.isnan(lo) else end
        return f"the window bound '{missing}' never happened in this trial; the value is empty"
    if hi < lo:
        return (
            f"the window from '{start}' (t = {lo:.2f} s) to '{end}' (t = {hi:.2f} s) is "
            "reversed; the value is empty"
        )
    if count == 0:
        return (
            f"the window from t = {lo:.2f} s to t = {hi:.2f} s holds no samples; the value is empty"
        )
    return None
