"""Checks of a measure's reduce that one field cannot see: its options, other signal and unit.

Like :mod:`softgrip_lab.protocol.checks` they read the raw YAML data. The tables here are the
protocol's view of :data:`softgrip_lab.data.reduces.REDUCES` (the data layer checks, at import,
that both name the same options and units).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

from softgrip_lab.core.columns import NUMERIC_COLUMNS
from softgrip_lab.core.errors import Problem
from softgrip_lab.core.names import did_you_mean
from softgrip_lab.core.units import split_unit, suffix_of_unit, unit_of_name
from softgrip_lab.protocol.events import EVENTS, event_label
from softgrip_lab.protocol.source import SourceDoc

#: The options each reduce needs (and only it may be given), by the YAML key that holds them.
REDUCE_OPTIONS: Mapping[str, tuple[str, ...]] = {
    "percentile": ("q",),
    "settling_time": ("band_pct",),
    "crossing_t": ("level",),
    "count_crossings": ("level",),
    "at_max_of": ("at_max_of",),
}

#: What each option is, for the message that asks for it.
_OPTION_TEXT = {
    "q": "(0..100)",
    "band_pct": "(the settling band, % of the step, e.g. band_pct: 2)",
    "level": "(in the signal's unit)",
    "at_max_of": "(the column whose peak picks the time)",
}

#: The result unit of the reduces of issue 15: ``s``, ``%``, a count (no unit), the signal's
#: unit (``signal``) or the signal's unit times s (``signal*s``); the older reduces keep the
#: signal's unit and are not checked (issue 15 left their names as they were).
REDUCE_UNITS: Mapping[str, str] = {
    "argmax_t": "s",
    "argmin_t": "s",
    "at_max_of": "signal",
    "integral": "signal*s",
    "rise_time": "s",
    "settling_time": "s",
    "overshoot_pct": "%",
    "crossing_t": "s",
    "count_crossings": "count",
}


def reduction_of(m: Mapping[str, Any]) -> str | None:
    """The reduce a raw measure asks for: ``reduce``, else ``at_max_of`` when that is given;
    None for one that is not a name (the model's own check says what is wrong with it)."""
    if m.get("reduce") is None and m.get("at_max_of") is not None:
        return "at_max_of"
    reduce = m.get("reduce")
    return reduce if isinstance(reduce, str) else None


def result_unit(reduce: str, signal: str) -> str | None:
    """The unit of a measure's value (``""``: a count, or a unitless signal's value), or None
    when it is not checked against the name (an older reduce, an unknown signal)."""
    kind = REDUCE_UNITS.get(reduce)
    if kind is None or signal not in NUMERIC_COLUMNS:
        return None
    base = unit_of_name(signal)  # a column's unit is one of BASE_UNITS, or none (F1_contact)
    if kind == "signal":
        return base or ""
    if kind == "signal*s":
        return f"{base}·s" if base else "s"  # a unitless 0/1 signal integrates to a duration
    return "" if kind == "count" else kind


def _wanted(option: str, m: Mapping[str, Any]) -> str:
    """What a missing option is, with the signal's unit for a level."""
    signal = m.get("signal")
    unit = unit_of_name(signal) if isinstance(signal, str) else None
    if option == "level" and unit:
        return f"level (in the signal's unit: {signal} is in {unit})"
    text = _OPTION_TEXT[option]
    return f"at_max_of: OTHER_SIGNAL {text}" if option == "at_max_of" else f"{option} {text}"


def _options(name: str, m: Mapping[str, Any], doc: SourceDoc) -> Iterator[Problem]:
    """A reduce without the option it needs, or an option its reduce does not use."""
    loc, reduce = ("measures", name), reduction_of(m)
    for option in REDUCE_OPTIONS.get(reduce, ()) if reduce else ():
        if m.get(option) is None:
            yield doc.problem(loc, f"measures.{name}: reduce: {reduce} needs {_wanted(option, m)}")
    for option in ("band_pct", "level"):
        users = [r for r, opts in REDUCE_OPTIONS.items() if option in opts]
        if m.get(option) is not None and reduce not in users:
            yield doc.problem(
                (*loc, option),
                f"measures.{name}: {option} = {m[option]} is used only with reduce: "
                f"{' or '.join(users)}, not with reduce: {reduce}; remove {option} or use "
                + (f"reduce: {users[0]}" if len(users) == 1 else "one of those reduces"),
            )


def _at_max_of(name: str, m: Mapping[str, Any], doc: SourceDoc) -> Iterator[Problem]:
    """at_max_of with another reduce, or naming no column; no reduce at all."""
    loc, other = ("measures", name), m.get("at_max_of")
    if other is None:
        if m.get("reduce") is None and m.get("signal") is not None:
            yield doc.problem((*loc, "reduce"), f"measures.{name}: missing required field 'reduce'")
        return
    if m.get("reduce") not in (None, "at_max_of"):
        yield doc.problem(
            (*loc, "reduce"),
            f"measures.{name}: at_max_of: {other} is a reduce of its own (this signal's value "
            f"when {other} peaks); remove reduce: {m['reduce']}",
        )
    if isinstance(other, str) and other not in NUMERIC_COLUMNS:
        hint = did_you_mean(other, NUMERIC_COLUMNS) or "; see `sglab steps` for the columns"
        yield doc.problem(
            (*loc, "at_max_of"), f"measures.{name}: at_max_of: unknown signal '{other}'{hint}"
        )


def _unit(name: str, m: Mapping[str, Any], doc: SourceDoc) -> Iterator[Problem]:
    """A name whose suffix declares another unit than the reduce's result has."""
    reduce, signal = reduction_of(m), m.get("signal")
    if not isinstance(reduce, str) or not isinstance(signal, str):
        return
    unit, declared = result_unit(reduce, signal), unit_of_name(name)
    if unit is None or declared is None or declared == unit:
        return
    stem = split_unit(name)[0]
    gives = f"gives {unit}" if unit else "gives a count or a number without a unit"
    fix = f"name it {stem}{suffix_of_unit(unit)}" if unit else f"name it {stem}"
    yield doc.problem(
        ("measures", name),
        f"measures.{name}: reduce: {reduce} of {signal} {gives}, but the name's suffix says "
        f"{declared} (reports label it so); {fix}",
        key=True,
    )


def reduce_problems(name: str, m: Mapping[str, Any], doc: SourceDoc) -> Iterator[Problem]:
    """Every problem of a measure's reduce, its options, other signal and name's unit."""
    yield from _options(name, m, doc)
    yield from _at_max_of(name, m, doc)
    yield from _unit(name, m, doc)


def event_filter_problems(
    bound: Mapping[str, Any], loc: tuple, doc: SourceDoc
) -> Iterator[Problem]:
    """Filters of a window bound that its event kind does not have (finger, to) or that need an
    event (nth); unknown kinds are the model's (a did-you-mean)."""
    where, event = ".".join(str(p) for p in loc), bound.get("event")
    if event is None:
        if bound.get("nth") is not None:
            yield doc.problem(
                (*loc, "nth"),
                f"{where}: nth = {bound['nth']} counts the occurrences of an event; it is used "
                "only with event:",
            )
        if bound.get("to") is not None:
            yield doc.problem((*loc, "to"), f"{where}: to: {bound['to']} needs event: mode")
        return
    spec = EVENTS.get(event) if isinstance(event, str) else None
    if spec is None:
        return
    if bound.get("finger") is not None and not spec.finger:
        yield doc.problem(
            (*loc, "finger"), f"{where}: event: {event} names no finger; remove finger"
        )
    if bound.get("to") is not None and not spec.to:
        yield doc.problem(
            (*loc, "to"),
            f"{where}: to: {bound['to']} is used only with event: mode, not with event: {event}",
        )


def bound_label(bound: Mapping[str, Any]) -> str:
    """How messages name a raw event bound (``F1 contact #2``)."""
    return event_label(
        str(bound.get("event")), bound.get("finger"), bound.get("to"), bound.get("nth")
    )
