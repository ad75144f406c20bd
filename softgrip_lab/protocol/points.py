"""Every sweep point validated, fast: each part of a protocol once per distinct resolution.

A part is one step, one measure, or one other top-level section. It depends only on the swept
parameters it references, so it takes at most the distinct combinations *their* values take
at the sweep's points (for grid parameters, the product of their value counts), not the
number of sweep points: a grid ``v: [10, 50]`` x ``k: 0..1999`` validates a pull step that uses
``${v}`` twice, not 4,000 times. Each distinct resolution is validated once, against the part's
own type (a pydantic ``TypeAdapter``), and walked for booleans given as numbers; a resolution
that fails is then located by validating the whole protocol at one point that has it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any, get_args

from pydantic import TypeAdapter, ValidationError

from softgrip_lab.core.errors import Problem
from softgrip_lab.core.strict import bool_message, bools_in
from softgrip_lab.protocol.fields import REF as REF  # re-exported: the gates read them here
from softgrip_lab.protocol.fields import WHOLE_REF as WHOLE_REF
from softgrip_lab.protocol.fields import field_refs, fill_text, is_condition
from softgrip_lab.protocol.sweep_space import SweepSpace, as_space

UNSUBSTITUTED = frozenset({"parameters", "sweep"})
SPLIT = ("steps", "measures")
"""Top-level sections whose items are parts of their own."""
UNSWEPT = frozenset({"vary"})
"""Sections that may not refer to a swept parameter at all (a problem of its own)."""

Loc = tuple[str | int, ...]
Sweep = SweepSpace | Mapping[str, Sequence[Any]]
"""The sweep's points, or a grid of them as ``{name: values}``."""
Validate = Callable[[Mapping[str, Any]], list[Problem]]


def substitute(node: Any, values: Mapping[str, Any], path: tuple, out: list) -> Any:
    """Replace ``${...}`` below ``node`` (:func:`~softgrip_lab.protocol.fields.fill_text`; a
    step's ``when:`` stays as written); unknown names and bad expressions go to ``out``."""
    if isinstance(node, dict):
        return {
            k: v if is_condition((*path, k)) else substitute(v, values, (*path, k), out)
            for k, v in node.items()
        }
    if isinstance(node, list):
        return [substitute(v, values, (*path, i), out) for i, v in enumerate(node)]
    if not isinstance(node, str) or "${" not in node:
        return node
    return fill_text(node, values, path, out)


def references(node: Any) -> set[str]:
    """Every parameter name referenced below ``node``."""
    if isinstance(node, dict):
        return set().union(*map(references, node.values())) if node else set()
    if isinstance(node, list):
        return set().union(*map(references, node)) if node else set()
    return field_refs(node) if isinstance(node, str) and "${" in node else set()


def _holes(node: Any, loc: Loc = ()) -> Any:
    """The tree of the keys leading to ``${...}`` strings below ``node`` (True at a string;
    a step's ``when:`` is no hole)."""
    if isinstance(node, str):
        return True if "${" in node else None
    items = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else ()
    )
    found = ((k, _holes(v, (*loc, k))) for k, v in items if not is_condition((*loc, k)))
    tree = {k: t for k, t in found if t is not None}
    return tree or None


def _fill(node: Any, holes: Any, values: Mapping[str, Any]) -> Any:
    """``node`` with its holes substituted; only the containers on the way to one are copied."""
    if holes is True:
        return fill_text(node, values, (), [])  # problems: worded by the loader at that point
    copy = dict(node) if isinstance(node, dict) else list(node)
    for key, sub in holes.items():
        copy[key] = _fill(node[key], sub, values)
    return copy


@dataclass(frozen=True)
class Part:
    """One independently validated piece of a protocol and the swept names it references."""

    loc: Loc
    raw: Any
    refs: tuple[str, ...]

    @cached_property
    def holes(self) -> Any:
        """Where the part's references are (see :func:`_holes`)."""
        return _holes(self.raw, self.loc)


def parts(data: Mapping[str, Any], swept: Sequence[str]) -> list[Part]:
    """The parts of ``data`` that reference at least one of the ``swept`` parameters."""
    found: list[Part] = []
    for key, value in data.items():
        if key in UNSUBSTITUTED or key in UNSWEPT:
            continue
        pieces: list[tuple[Loc, Any]]
        if key in SPLIT and isinstance(value, (list, dict)):
            items = enumerate(value) if isinstance(value, list) else value.items()
            pieces = [((key, k), v) for k, v in items]
        else:
            pieces = [((key,), value)]
        for loc, raw in pieces:
            used = references(raw)
            refs = tuple(n for n in swept if n in used)
            if refs:
                found.append(Part(loc, raw, refs))
    return found


@lru_cache(maxsize=64)
def _adapter(model: type, key: str, item: bool) -> tuple[TypeAdapter, Any]:
    """The adapter and the type of top-level field ``key`` (of one item of it with ``item``)."""
    info = model.model_fields[key]  # type: ignore[attr-defined]
    tp = info.annotation
    if item:  # list[X] -> X, dict[str, X] -> X
        tp = get_args(tp)[-1]
    else:
        tp = info.rebuild_annotation()
    return TypeAdapter(tp), tp


def part_type(model: type, loc: Loc) -> tuple[TypeAdapter, Any]:
    """The adapter and type that validate the part at ``loc`` of the protocol ``model``."""
    return _adapter(model, str(loc[0]), len(loc) > 1)


def distinct(values: Sequence[Any]) -> list[Any]:
    """``values`` without repeats, in order (``1``, ``1.0`` and ``true`` stay distinct)."""
    return list({(type(v), v): v for v in values}.values())


def combos(part: Part, grid: Sweep) -> Iterator[dict[str, Any]]:
    """Every distinct combination of the values the swept names the part references take at
    the sweep's points (zipped and listed values are not crossed)."""
    return as_space(grid).combos(part.refs)


def resolve_part(part: Part, params: Mapping[str, Any], combo: Mapping[str, Any]) -> Any:
    """The part's data with parameters (defaults and overrides, then ``combo``) substituted
    (what :func:`substitute` gives, copying only what holds a reference)."""
    holes = part.holes
    return part.raw if holes is None else _fill(part.raw, holes, {**params, **combo})


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        return str(int(v))  # range values are floats: 3, not 3.0
    return str(v)


def shown(combo: Mapping[str, Any]) -> str:
    """``v = 50, k = 3``, values as the protocol writes them."""
    return ", ".join(f"{k} = {_value(v)}" for k, v in combo.items())


@dataclass
class _Failure:
    """The first combination failing one way, and how many more fail the same way."""

    combo: dict[str, Any]
    more: int = 0


def _signature(exc: ValidationError) -> tuple:
    return tuple((e["type"], e["loc"]) for e in exc.errors(include_url=False))


def _at(combo: Mapping[str, Any], more: int, part: Part) -> str:
    names = ", ".join(part.refs)
    tail = f"; and at {more} more value(s) of {names}" if more else ""
    return f" (at {shown(combo)}{tail})"


def _scan(
    part: Part,
    model: type,
    params: Mapping[str, Any],
    grid: SweepSpace,
    data: Mapping[str, Any],
) -> dict[tuple, _Failure]:
    """Validate every distinct resolution of ``part``; failures grouped by how they fail."""
    adapter, tp = part_type(model, part.loc)
    failures: dict[tuple, _Failure] = {}
    for combo in combos(part, grid):
        value = resolve_part(part, params, combo)
        keys: list[tuple] = []
        if any(isinstance(v, bool) for v in combo.values()):  # literal ones: at the defaults
            keys += [
                ("bool", loc, bool_message(loc, _placed(data, part.loc, value)))
                for loc in bools_in(tp, value, part.loc)
            ]
        try:
            adapter.validate_python(value)
        except ValidationError as exc:
            keys.append(("schema", _signature(exc)))
        for key in keys:
            if key in failures:
                failures[key].more += 1
            else:
                failures[key] = _Failure(combo)
    return failures


def _placed(data: Mapping[str, Any], loc: Loc, value: Any) -> Mapping[str, Any]:
    """A shallow view of ``data`` with ``value`` at ``loc`` (for rendering a location)."""
    top = dict(data)
    key = str(loc[0])  # a location starts at a top-level key
    if len(loc) == 1:
        top[key] = value
    else:
        holder = top.get(key)
        copy: Any = list(holder) if isinstance(holder, list) else dict(holder or {})
        copy[loc[1]] = value
        top[key] = copy
    return top


def point_problems(
    doc: Any,
    model: type,
    params: Mapping[str, Any],
    grid: Sweep,
    validate: Validate,
) -> list[Problem]:
    """Problems of the protocol at every sweep point, each at the first values that show it.

    ``validate(values)`` gives the located problems of the whole protocol at those values; it
    is called only for a resolution that failed, to word and locate its problems.
    """
    at_defaults = {str(p) for p in validate(params)}
    found: dict[str, Problem] = {}
    space = as_space(grid)
    for part in parts(doc.data, space.names):
        for key, failure in _scan(part, model, params, space, doc.data).items():
            suffix = _at(failure.combo, failure.more, part)
            if key[0] == "bool":
                p = doc.problem(key[1], key[2] + suffix)
                found.setdefault(key[2], p)
                continue
            for p in validate({**params, **failure.combo}):
                if str(p) not in at_defaults and p.message not in found:
                    found[p.message] = Problem(p.path, p.line, p.col, p.message + suffix)
    return list(found.values())


def variants(
    doc_data: Mapping[str, Any],
    model: type,
    loc: Loc,
    params: Mapping[str, Any],
    grid: Sweep,
) -> Iterator[tuple[dict[str, Any], Any]]:
    """(combination, validated value) of every distinct resolution of the part at ``loc`` that
    validates; one ``({}, value)`` when it references nothing swept."""
    node: Any = doc_data
    for elem in loc:
        node = (
            node.get(elem)
            if isinstance(node, dict)
            else (
                node[elem]
                if isinstance(node, list) and isinstance(elem, int) and elem < len(node)
                else None
            )
        )
    used = references(node)
    space = as_space(grid)
    part = Part(loc, node, tuple(n for n in space.names if n in used))
    adapter = part_type(model, loc)[0]
    for combo in combos(part, space):
        try:
            yield combo, adapter.validate_python(resolve_part(part, params, combo))
        except ValidationError:
            continue  # reported by the loader
