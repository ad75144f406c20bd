"""Checks of ``sweep.zip`` and ``sweep.points`` on the raw data, each located at its YAML node.

A zipped or listed name must be a declared parameter, swept in one place only (the grid, the
zip or the points) and no column of summary.csv's own; zipped lists need equal lengths; every
listed point sets the same parameters. The pydantic model checks the types.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator, Mapping, Sequence
from typing import Any

from softgrip_lab.core.errors import Problem
from softgrip_lab.core.names import did_you_mean
from softgrip_lab.protocol.source import SourceDoc

ONE_PLACE = "sweep a parameter in one place only (grid, zip or points)"


def _dict(value: Any) -> Mapping[str, Any]:
    return value if isinstance(value, dict) else {}


def _points(sweep: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    points = sweep.get("points")
    return [_dict(p) for p in points] if isinstance(points, list) else []


def swept_names(data: Mapping[str, Any]) -> list[str]:
    """Every name the raw sweep section sweeps (grid, zip, then points), once each."""
    sweep = _dict(data.get("sweep"))
    names = [*_dict(sweep.get("grid")), *_dict(sweep.get("zip"))]
    names += [n for p in _points(sweep) for n in p]
    return list(dict.fromkeys(names))


def _name_problem(
    doc: SourceDoc, loc: tuple, where: str, name: str, earlier: Mapping[str, str], reserved: Any
) -> Problem | None:
    """A zipped or listed name that is undeclared, swept elsewhere, or a summary.csv column."""
    declared = _dict(doc.data.get("parameters"))
    if name not in declared:
        hint = did_you_mean(name, declared) or "; declare it under parameters:"
        return doc.problem(loc, f"{where}: '{name}' is not a declared parameter{hint}", key=True)
    if name in earlier:
        why = f"is also swept by {earlier[name]}; {ONE_PLACE}"
        return doc.problem(loc, f"{where}: '{name}' {why}", key=True)
    if name in reserved:
        why = (
            f"is a column summary.csv has of its own ({', '.join(reserved)}); rename the parameter"
        )
        return doc.problem(loc, f"{where}: '{name}' {why}", key=True)
    return None


def _zip_problems(
    doc: SourceDoc, zipped: Mapping[str, Any], earlier: Mapping[str, str], reserved: Any
) -> Iterator[Problem]:
    first: tuple[str, int] | None = None
    for name, values in zipped.items():
        loc = ("sweep", "zip", name)
        problem = _name_problem(doc, loc, "sweep.zip", name, earlier, reserved)
        if problem is not None:
            yield problem
        if not isinstance(values, list):
            continue  # the model says what it must be
        if not values:
            yield doc.problem(loc, f"sweep.zip.{name}: the list of values is empty")
        elif first is None:
            first = (name, len(values))
        elif len(values) != first[1]:
            yield doc.problem(
                loc,
                f"sweep.zip.{name}: {len(values)} value(s), but sweep.zip.{first[0]} has "
                f"{first[1]}; zipped lists need one value per point, the same number each",
            )


def _missing(doc: SourceDoc, points: Sequence[Mapping[str, Any]]) -> Iterator[Problem]:
    """Points that do not set a parameter another point sets."""
    names = list(dict.fromkeys(n for p in points for n in p))
    for i, point in enumerate(points):
        lacks = [n for n in names if n not in point]
        if not lacks:
            continue
        shown = ", ".join(
            f"'{n}' (sweep.points[{next(k for k, p in enumerate(points) if n in p)}] sets it)"
            for n in lacks
        )
        yield doc.problem(
            ("sweep", "points", i),
            f"sweep.points[{i}]: no value for {shown}; every point must set the same parameters",
        )


def _points_problems(
    doc: SourceDoc, raw: Any, earlier: Mapping[str, str], reserved: Any
) -> Iterator[Problem]:
    if not isinstance(raw, list):
        return  # the model says what it must be
    if not raw:
        yield doc.problem(("sweep", "points"), "sweep.points: the list of points is empty")
        return
    points = [p for p in raw if isinstance(p, dict)]
    if len(points) == len(raw) and not any(points):
        yield doc.problem(("sweep", "points"), "sweep.points: the points set no parameter")
        return
    reported: set[str] = set()
    for i, point in enumerate(raw):
        for name in _dict(point):
            where = f"sweep.points[{i}]"
            found = _name_problem(doc, ("sweep", "points", i, name), where, name, earlier, reserved)
            if found is not None and name not in reported:  # once, at its first point
                reported.add(name)
                yield found
    if len(points) == len(raw):
        yield from _missing(doc, points)


def shape_problems(doc: SourceDoc, reserved: Collection[str]) -> list[Problem]:
    """Every problem of ``sweep.zip`` and ``sweep.points`` (see the module docstring)."""
    sweep = _dict(doc.data.get("sweep"))
    earlier = dict.fromkeys(_dict(sweep.get("grid")), "sweep.grid")
    found = list(_zip_problems(doc, _dict(sweep.get("zip")), earlier, reserved))
    earlier.update(dict.fromkeys(_dict(sweep.get("zip")), "sweep.zip"))
    found += _points_problems(doc, sweep.get("points"), earlier, reserved)
    return found
