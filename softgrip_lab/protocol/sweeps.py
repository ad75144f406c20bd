"""A sweep's size, counted before any value is built, and the names its summary.csv will hold.

A range is counted arithmetically (``{start: 0, stop: 1e308, step: 1}`` is refused at once, not
built); a sweep with no points, more trials than the limit, or values that collide once rounded
is a located problem; so is a name that would give ``summary.csv`` two columns of one name.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterator, Mapping
from typing import Any

from softgrip_lab.core.errors import Problem
from softgrip_lab.protocol.models import ProtocolBase, SweepRange
from softgrip_lab.protocol.source import SourceDoc
from softgrip_lab.protocol.sweep_checks import swept_names
from softgrip_lab.protocol.sweep_space import Block, SweepSpace

RESERVED = ("trial", "repeat", "status", "reason")
"""summary.csv's own columns (``sample`` too, with a ``vary:`` section)."""


def _count(spec: list[Any] | SweepRange) -> float:
    return spec.count() if isinstance(spec, SweepRange) else len(spec)


def _entries(model: ProtocolBase, pinned: Collection[str]) -> dict[str, list[Any] | SweepRange]:
    grid = model.sweep.grid if model.sweep is not None else {}
    return {n: spec for n, spec in grid.items() if n not in pinned}


def _sizes(doc: SourceDoc, entries: Mapping[str, list[Any] | SweepRange]) -> Iterator[Problem]:
    for name, spec in entries.items():
        if isinstance(spec, SweepRange) and spec.count() == 0:
            yield doc.problem(
                ("sweep", "grid", name),
                f"sweep.grid.{name}: the range {spec} has no "
                f"values; stop = {spec.stop:g} must be at or above start = "
                f"{spec.start:g}",
            )


def declared_swept(model: ProtocolBase) -> list[str]:
    """The names the model's sweep varies: the grid's, the zip's, then the listed points'."""
    sweep = model.sweep
    if sweep is None:
        return []
    return list(dict.fromkeys([*sweep.grid, *sweep.zip, *(n for p in sweep.points for n in p)]))


def _blocks(model: ProtocolBase, pinned: Collection[str]) -> list[tuple[str, int]]:
    """(how the message names it, size) of the zip and the listed points, unless pinned away."""
    sweep, out = model.sweep, []
    if sweep is not None and any(n not in pinned for n in sweep.zip):
        names = ", ".join(n for n in sweep.zip if n not in pinned)
        out.append((f"zipped values of {names}", len(next(iter(sweep.zip.values())))))
    if sweep is not None and any(n not in pinned for p in sweep.points for n in p):
        out.append(("listed points", len(sweep.points)))
    return out


def count_problems(
    doc: SourceDoc, model: ProtocolBase, pinned: Collection[str], max_trials: int
) -> list[Problem]:
    """Empty ranges, and a sweep over ``max_trials`` trials (counted, not built)."""
    entries = _entries(model, pinned)
    found = list(_sizes(doc, entries))
    repeats = model.sweep.repeats if model.sweep is not None else 1
    samples = model.vary.samples if model.vary is not None else 1
    blocks = _blocks(model, pinned)
    counts = [_count(spec) for spec in entries.values()] + [n for _, n in blocks]
    if found or 0 in counts:  # an empty list is reported by the cross-reference checks
        return found
    points = math.prod(counts)
    trials = points * repeats * samples
    if trials <= max_trials:
        return found
    if math.isinf(points):
        biggest = max(entries, key=lambda n: _count(entries[n]))
        return [
            doc.problem(
                ("sweep", "grid", biggest),
                f"sweep.grid.{biggest}: the range {entries[biggest]} "
                f"has too many values to count; the limit is {max_trials} trials",
            )
        ]
    shown = " x ".join(
        [f"{_count(s):.0f} values of {n}" for n, s in entries.items()]
        + [f"{n} {what}" for what, n in blocks]
    )
    if model.vary is None:
        message = (
            f"sweep: {shown} x {repeats} repeat(s) = {trials:.0f} trials exceed the "
            f"limit of {max_trials} trials"
        )
        return [doc.problem(("sweep",), message)]
    return [
        doc.problem(
            ("vary", "samples"),
            f"vary.samples: {points:.0f} point(s) x {samples} "
            f"samples x {repeats} repeat(s) = {trials:.0f} trials exceed the limit "
            f"of {max_trials} trials",
        )
    ]


def sweep_space(model: ProtocolBase, pinned: Collection[str], max_trials: int) -> SweepSpace:
    """The sweep's points (grid x zip x points) without the parameters pinned by ``--set``;
    empty when it has no points or more than ``max_trials`` (:func:`count_problems` says so),
    and only for a sweep whose zip and points have no problem (:func:`shape_problems`)."""
    grid = sweep_grid(model, pinned, max_trials)
    sweep = model.sweep
    if sweep is None or (not grid and _entries(model, pinned)):
        return SweepSpace.of_grid(grid)
    blocks = list(SweepSpace.of_grid(grid).blocks)
    if sweep.zip:
        names = tuple(sweep.zip)
        blocks.append(Block("zip", names, tuple(zip(*sweep.zip.values()))))
    if sweep.points:
        names = tuple(dict.fromkeys(n for p in sweep.points for n in p))
        blocks.append(
            Block("points", names, tuple(tuple(p[n] for n in names) for p in sweep.points))
        )
    space = SweepSpace(tuple(blocks)).without(pinned)
    return space if len(space) <= max_trials else SweepSpace()


def sweep_grid(
    model: ProtocolBase, pinned: Collection[str], max_trials: int
) -> dict[str, list[Any]]:
    """The sweep grid as value lists, without the parameters pinned by ``--set``; empty when
    it has no points or more than ``max_trials`` (:func:`count_problems` says so)."""
    entries = _entries(model, pinned)
    counts = [_count(spec) for spec in entries.values()]
    if 0 in counts or math.prod(counts) > max_trials:
        return {}
    return {
        n: spec.values() if isinstance(spec, SweepRange) else list(spec)
        for n, spec in entries.items()
    }


def grid_problems(
    doc: SourceDoc, model: ProtocolBase, grid: Mapping[str, list[Any]]
) -> list[Problem]:
    """Ranges whose values collide once rounded to 12 decimals (a step finer than that)."""
    found = []
    for name, values in grid.items():
        spec = model.sweep.grid.get(name) if model.sweep is not None else None
        if isinstance(spec, SweepRange) and len(set(values)) < len(values):
            found.append(
                doc.problem(
                    ("sweep", "grid", name, "step"),
                    f"sweep.grid.{name}: step = "
                    f"{spec.step:g} is finer than the 1e-12 resolution of sweep "
                    "values (they are rounded to 12 decimals)",
                )
            )
    return found


def _keys(data: Any, *path: str) -> list[str]:
    for key in path:
        data = data.get(key) if isinstance(data, dict) else None
    return list(data) if isinstance(data, dict) else []


def _clash(
    name: str, reserved: Collection[str], swept: Collection[str], varied: Collection[str]
) -> str | None:
    if name == "":
        return "needs a name, not ''"
    if name in reserved:
        return f"is a column summary.csv has of its own ({', '.join(reserved)})"
    if name in swept:
        return "is also a swept parameter"
    return "is also a varied parameter" if name in varied else None


def reserved_columns(data: Mapping[str, Any]) -> tuple[str, ...]:
    """summary.csv's own columns for this protocol (``sample`` too, with a ``vary:`` section)."""
    return (*RESERVED, "sample") if isinstance(data.get("vary"), dict) else RESERVED


def name_problems(doc: SourceDoc) -> list[Problem]:
    """Swept parameters and measures whose names summary.csv already has, or that are empty."""
    data = doc.data
    grid, varied = _keys(data, "sweep", "grid"), _keys(data, "vary", "parameters")
    reserved = reserved_columns(data)
    swept = swept_names(data)
    found = []
    if "" in _keys(data, "parameters"):
        found.append(
            doc.problem(
                ("parameters", ""), "parameters: a parameter needs a name, not ''", key=True
            )
        )
    for name in grid:
        if name in reserved:
            found.append(
                doc.problem(
                    ("sweep", "grid", name),
                    f"sweep.grid: '{name}' is a column "
                    f"summary.csv has of its own ({', '.join(reserved)}); "
                    "rename the parameter",
                    key=True,
                )
            )
    for name in _keys(data, "measures"):
        clash = _clash(name, reserved, swept, varied)
        if clash is not None:
            found.append(
                doc.problem(
                    ("measures", name),
                    f"measures: '{name}' {clash}; summary.csv needs one column per name",
                    key=True,
                )
            )
    return found
