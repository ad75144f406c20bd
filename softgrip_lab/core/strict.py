"""Strict numbers: a YAML boolean given where only a number is allowed is a problem.

Pydantic's lax mode reads ``true`` as 1 in a float or int field, so ``radius_mm: true`` would run
with 1 mm. Strict mode would also refuse the text numbers YAML 1.1 leaves as strings (``1e-3``),
so instead the data is walked along the model types, before validation, and every boolean met
at a number-only field is reported, located. The walk follows what pydantic would pick: a tagged
union's member by its tag, a plain union of models by the keys the data has.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from types import NoneType, UnionType
from typing import Annotated, Any, Union, get_args, get_origin

from pydantic import BaseModel
from pydantic.fields import FieldInfo

Loc = tuple[str | int, ...]
NUMBERS = (int, float)


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _unwrap(tp: Any) -> tuple[Any, str | None]:
    """Strip ``Annotated`` layers, keeping a string discriminator found on the way."""
    disc = None
    while get_origin(tp) is Annotated:
        tp, *meta = get_args(tp)
        for info in meta:
            if isinstance(info, FieldInfo) and isinstance(info.discriminator, str):
                disc = info.discriminator
    return tp, disc


def _members(tp: Any) -> tuple[Any, ...]:
    """The members of a union (``None`` left out), else ``()``."""
    if get_origin(tp) in (Union, UnionType):
        return tuple(m for m in get_args(tp) if m is not NoneType)
    return ()


def _numeric_only(tp: Any) -> bool:
    """True when ``tp`` takes numbers and no booleans or text (``float``, ``int | None``)."""
    tp = _unwrap(tp)[0]
    members = _members(tp) or (tp,)
    return all(_unwrap(m)[0] in NUMBERS for m in members)


def _fields(model: type[BaseModel]) -> Iterator[tuple[str, Any]]:
    """(key as written in YAML, annotation) of every field of ``model``."""
    for name, info in model.model_fields.items():
        yield (info.alias or name), info.annotation


def _pick(members: Sequence[Any], data: Any, disc: str | None) -> list[Any]:
    """The union members ``data`` is validated against."""
    if disc is not None and isinstance(data, Mapping):
        tag = data.get(disc)
        for m in members:
            info = _unwrap(m)[0].model_fields.get(disc) if _is_model(_unwrap(m)[0]) else None
            if info is not None and tag in get_args(info.annotation):
                return [m]
        return []
    if isinstance(data, Mapping):  # a plain union of models: the ones that know every key
        models = [m for m in members if _is_model(_unwrap(m)[0])]
        fit = [m for m in models if set(data) <= {k for k, _ in _fields(_unwrap(m)[0])}]
        return fit[:1] or models[:1]
    return [m for m in members if get_origin(_unwrap(m)[0]) in (list, dict)]


def bools_in(tp: Any, data: Any, loc: Loc = ()) -> Iterator[Loc]:
    """The locations below ``loc`` where ``data`` has a boolean that ``tp`` takes as a number."""
    tp, disc = _unwrap(tp)
    if isinstance(data, bool):
        if _numeric_only(tp):
            yield loc
        return
    members = _members(tp)
    if members:
        for member in _pick(members, data, disc):
            yield from bools_in(member, data, loc)
    elif _is_model(tp) and isinstance(data, Mapping):
        for key, annotation in _fields(tp):
            if key in data:
                yield from bools_in(annotation, data[key], (*loc, key))
    elif get_origin(tp) is list and isinstance(data, list):
        (item,) = get_args(tp) or (Any,)
        for i, value in enumerate(data):
            yield from bools_in(item, value, (*loc, i))
    elif get_origin(tp) is dict and isinstance(data, Mapping):
        value_tp = get_args(tp)[1] if get_args(tp) else Any
        for key, value in data.items():
            yield from bools_in(value_tp, value, (*loc, key))


def where(loc: Loc, data: Mapping[str, Any], root: str = "protocol") -> str:
    """``steps[2] (ramp).to_deg``-style rendering of a location in the ``root`` file's ``data``."""
    parts: list[str] = []
    node: Any = data
    for elem in loc:
        parts.append(f"[{elem}]" if isinstance(elem, int) else f".{elem}" if parts else elem)
        try:
            node = node[elem]
        except (KeyError, IndexError, TypeError):
            node = None
        if (
            isinstance(elem, int)
            and isinstance(node, Mapping)
            and isinstance(node.get("kind"), str)
        ):
            parts.append(f" ({node['kind']})")
    return "".join(parts) or root


def bool_message(loc: Loc, data: Mapping[str, Any], root: str = "protocol") -> str:
    """The problem of a boolean at ``loc``: what, where, and what is wanted instead."""
    head, field = where(loc[:-1], data, root), loc[-1]
    value = "true" if _get(data, loc) else "false"
    return (
        f"{head}: {field} = {value} is not a number (a boolean is never read as 1 or 0)"
        if isinstance(field, str)
        else f"{where(loc, data, root)}: {value} is not a number"
    )


def _get(data: Any, loc: Loc) -> Any:
    for elem in loc:
        data = data[elem]
    return data
