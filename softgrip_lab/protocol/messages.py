"""Turn pydantic validation errors into located, plain-language problems."""

from __future__ import annotations

import inspect
import re
import types
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo
from pydantic_core import ErrorDetails

from softgrip_lab.core.errors import Problem
from softgrip_lab.core.names import did_you_mean
from softgrip_lab.protocol.source import SourceDoc

Loc = tuple[str | int, ...]


# --- following a pydantic loc through the model classes ---------------------------------------


@dataclass
class _Trail:
    """Where a pydantic ``loc`` leads, in the YAML data and in the model classes."""

    data: list[str | int] = field(default_factory=list)
    tags: dict[int, str] = field(default_factory=dict)  # data index -> tagged-union tag
    choices: list[tuple[tuple[Any, ...], str]] = field(default_factory=list)  # smart unions
    tp: Any = None  # annotation at the end of the trail; None once it left the models
    disc: str | None = None  # discriminator given on the field holding ``tp``
    owner: type[BaseModel] | None = None  # model whose field the last element names
    unit: str | None = None
    key_tp: Any = None  # key type of the dict ``tp`` came from
    key: bool = False  # the error is about a dict key, not its value


def _is_model(tp: Any) -> bool:
    return inspect.isclass(tp) and issubclass(tp, BaseModel)


def _unit(info: FieldInfo) -> str | None:
    extra = info.json_schema_extra
    return str(extra["unit"]) if isinstance(extra, dict) and extra.get("unit") else None


def _members(tp: Any) -> list[Any]:
    if get_origin(tp) in (Union, types.UnionType):
        return [arg for arg in get_args(tp) if arg is not type(None)]
    return []


def _unwrap(tp: Any, disc: str | None, unit: str | None) -> tuple[Any, str | None, str | None]:
    """Strip ``Annotated`` and ``Optional``, collecting a discriminator and unit on the way."""
    while True:
        if get_origin(tp) is Annotated:
            tp, *meta = get_args(tp)
            for info in (m for m in meta if isinstance(m, FieldInfo)):
                disc = info.discriminator if isinstance(info.discriminator, str) else disc
                unit = _unit(info) or unit
        elif len(_members(tp)) == 1:  # Optional[X]: pydantic adds no loc element for it
            tp = _members(tp)[0]
        else:
            return tp, disc, unit


def _model_field(model: Any, name: str | int) -> FieldInfo | None:
    for field_name, info in model.model_fields.items() if _is_model(model) else ():
        if name in (field_name, info.alias, info.validation_alias):
            return info
    return None


def _literal_values(tp: Any) -> list[str]:
    tp = _unwrap(tp, None, None)[0]
    return [str(arg) for arg in get_args(tp)] if get_origin(tp) is Literal else []


def _tags_of(model: Any, disc: str) -> list[str]:
    info = _model_field(_unwrap(model, None, None)[0], disc)
    return _literal_values(info.annotation) if info is not None else []


def _pick(members: list[Any], label: str, disc: str | None) -> Any:
    """The union member pydantic names ``label``: a tag, a class name, or ``list[...]``."""
    for member in (_unwrap(m, None, None)[0] for m in members):
        if disc and label in _tags_of(member, disc):
            return member
        name = str(getattr(get_origin(member) or member, "__name__", "")).lower()
        if name and (label.lower() == name or label.lower().startswith(name + "[")):
            return member
    return None


def _child(t: _Trail, tp: Any, elem: str | int) -> None:
    origin, args = get_origin(tp), get_args(tp)
    t.owner, t.disc, t.tp, t.key_tp = None, None, None, None
    if _is_model(tp):
        t.owner, info = tp, _model_field(tp, elem)
        if info is not None:
            t.tp, t.unit = info.annotation, _unit(info)
            t.disc = info.discriminator if isinstance(info.discriminator, str) else None
    elif origin in (list, set, frozenset, Sequence) and isinstance(elem, int) and args:
        t.tp = args[0]
    elif origin is tuple and isinstance(elem, int) and args:
        t.tp = args[0] if args[-1] is Ellipsis else dict(enumerate(args)).get(elem)
    elif origin in (dict, Mapping) and len(args) == 2:
        t.key_tp, t.tp = args


def _walk(model: type[BaseModel], loc: Sequence[str | int]) -> _Trail:
    """Follow ``loc`` through ``model``, separating union labels from YAML data keys."""
    t = _Trail(tp=model)
    for elem in loc:
        tp, disc, t.unit = _unwrap(t.tp, t.disc, t.unit)
        members = _members(tp)
        if elem == "[key]" and t.key_tp is not None:
            t.tp, t.key = t.key_tp, True
        # Pydantic puts the chosen member's label (the tag, for tagged unions) into loc after
        # the union's own position; the YAML has no such level.
        elif members and isinstance(elem, str):
            if disc and t.data:
                t.tags[len(t.data) - 1] = elem
            elif not disc:
                t.choices.append(((tuple(t.data), *(c[1] for c in t.choices)), elem))
            t.tp, t.disc = _pick(members, elem, disc), None
        else:
            t.data.append(elem)
            _child(t, tp, elem)
    return t


def _union_at(t: _Trail) -> tuple[str | None, list[str]]:
    """Discriminator and allowed tags of the tagged union the trail ends on."""
    tp, disc, _ = _unwrap(t.tp, t.disc, None)
    return (disc, [tag for m in _members(tp) for tag in _tags_of(m, disc)]) if disc else (None, [])


# --- wording ------------------------------------------------------------------------------


def _render(data: Sequence[str | int], tags: Mapping[int, str], root: str) -> str:
    parts: list[str] = []
    for i, elem in enumerate(data):
        parts.append(f"[{elem}]" if isinstance(elem, int) else f".{elem}" if parts else elem)
        if i in tags:
            parts.append(f" ({tags[i]})")
    return "".join(parts) or root


def _show(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return {True: "true", False: "false", None: "null"}[value]
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _number(value: Any) -> str:
    # Pydantic reports le=20 on a float field as 20.0; the author wrote 20.
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return str(value)


@dataclass(frozen=True)
class _Error:
    """One pydantic error, seen through its trail in the data and the models."""

    detail: ErrorDetails
    trail: _Trail
    root: str

    @property
    def ctx(self) -> dict[str, Any]:
        """Pydantic's error context, empty when absent."""
        return dict(self.detail.get("ctx") or {})

    @property
    def field(self) -> str | None:
        """The field the error is about, when the last data element is a name."""
        last = self.trail.data[-1] if self.trail.data and not self.trail.key else None
        return last if isinstance(last, str) else None

    @property
    def where(self) -> str:
        """The enclosing object: the data path without the field (or dict key)."""
        data = self.trail.data[:-1] if self.field or self.trail.key else self.trail.data
        return _render(data, self.trail.tags, self.root)

    @property
    def where_full(self) -> str:
        """The whole data path, field included."""
        return _render(self.trail.data, self.trail.tags, self.root)

    @property
    def unit(self) -> str:
        """`` unit`` of the value, from its field or an ``Annotated`` item type; or ``""``."""
        unit = _unwrap(self.trail.tp, None, self.trail.unit)[2]
        return f" {unit}" if unit else ""

    def subject(self, sep: str = " = ") -> str:
        """``field = value``, ``key 'x'``, or just the value of a list item."""
        shown = _show(self.detail.get("input"))
        name = "key" if self.trail.key else self.field
        return f"{name}{' ' if self.trail.key else sep}{shown}" if name else shown

    def choices(self) -> list[str]:
        """The values a ``Literal`` allows, from the model or else from pydantic's text."""
        found = _literal_values(self.trail.tp)
        return found or re.findall(r"'([^']*)'", str(self.ctx.get("expected", "")))


_BOUNDS = {
    "less_than_equal": ("le", "exceeds the limit of"),
    "less_than": ("lt", "must be below"),
    "greater_than_equal": ("ge", "is below the minimum of"),
    "greater_than": ("gt", "must be above"),
}

_NOT_A = {
    **dict.fromkeys(("float_parsing", "float_type"), "a number"),
    **dict.fromkeys(("int_parsing", "int_type", "int_from_float"), "a whole number"),
    **dict.fromkeys(("bool_parsing", "bool_type"), "a boolean (true or false)"),
    **dict.fromkeys(("dict_type", "model_type", "model_attributes_type"), "a mapping"),
    "string_type": "text",
    "list_type": "a list",
    "finite_number": "a finite number",
}


# --- one handler per pydantic error type ----------------------------------------------------


def _extra(e: _Error) -> str:
    name, owner = str(e.trail.data[-1]), e.trail.owner
    allowed = [info.alias or n for n, info in owner.model_fields.items()] if owner else []
    hint = did_you_mean(name, allowed) or (f"; allowed: {', '.join(allowed)}" if allowed else "")
    return f"{e.where}: unknown field '{name}'{hint}"


def _missing(e: _Error) -> str:
    return f"{e.where}: missing required field '{e.field}'" if e.field else _generic(e)


def _tag_names(e: _Error) -> tuple[str, list[str]]:
    disc, tags = _union_at(e.trail)
    disc = disc or str(e.ctx.get("discriminator", "kind")).strip("'")
    return disc, tags or re.findall(r"'([^']*)'", str(e.ctx.get("expected_tags", "")))


def _tag_invalid(e: _Error) -> str:
    disc, tags = _tag_names(e)
    tag = str(e.ctx.get("tag", ""))
    noun = "step kind" if any("step" in str(x) for x in e.trail.data) else disc
    hint = did_you_mean(tag, tags) or (f"; one of: {', '.join(tags)}" if tags else "")
    return f"{e.where_full}: unknown {noun} '{tag}'{hint}"


def _tag_missing(e: _Error) -> str:
    disc, tags = _tag_names(e)
    return f"{e.where_full}: missing '{disc}'" + (f"; one of: {', '.join(tags)}" if tags else "")


def _bound(e: _Error) -> str:
    key, words = _BOUNDS[e.detail["type"]]
    return f"{e.where}: {e.subject()} {words} {_number(e.ctx.get(key))}{e.unit}"


def _literal(e: _Error) -> str:
    choices = e.choices()
    hint = did_you_mean(str(e.detail.get("input")), choices)
    return f"{e.where}: {e.subject(' ')} is not one of {', '.join(choices)}{hint}"


def _not_a(e: _Error) -> str:
    message = f"{e.where}: {e.subject()} is not {_NOT_A[e.detail['type']]}"
    disc, tags = _union_at(e.trail)
    if disc and tags:
        message += f"; expected a mapping with '{disc}' (one of: {', '.join(tags)})"
    return message


def _value_error(e: _Error) -> str:
    text = e.detail["msg"].removeprefix("Value error, ").removeprefix("Assertion failed, ")
    return f"{e.where_full}: {text}"


def _generic(e: _Error) -> str:
    if e.field is None and not e.trail.key:
        return f"{e.where_full}: {e.detail['msg']}"
    return f"{e.where}: {e.subject(': ') if e.trail.key else e.field}: {e.detail['msg']}"


_HANDLERS: dict[str, Callable[[_Error], str]] = {
    "extra_forbidden": _extra,
    "missing": _missing,
    "union_tag_invalid": _tag_invalid,
    "union_tag_not_found": _tag_missing,
    "literal_error": _literal,
    "value_error": _value_error,
    "assertion_error": _value_error,
    **dict.fromkeys(_BOUNDS, _bound),
    **dict.fromkeys(_NOT_A, _not_a),
}


def _located(e: _Error) -> tuple[str, Loc, bool]:
    """The message, the data path to point at, and whether to point at the key node."""
    message = _HANDLERS.get(e.detail["type"], _generic)(e)
    data = tuple(e.trail.data)
    if e.detail["type"] == "union_tag_invalid":
        data = (*data, _tag_names(e)[0])  # at the bad tag's value
    return message, data, e.trail.key or e.detail["type"] == "extra_forbidden"


# --- non-discriminated unions: one message per value, not one per member ----------------------


def _best_members(errors: list[_Error]) -> list[_Error]:
    """Keep, per union, the errors of the members that got deepest into the value."""
    depth: dict[tuple[Any, ...], dict[str, int]] = {}
    for e in errors:
        for union, label in e.trail.choices:
            per = depth.setdefault(union, {})
            per[label] = max(per.get(label, 0), len(e.trail.data))
    return [
        e
        for e in errors
        if all(depth[u][label] == max(depth[u].values()) for u, label in e.trail.choices)
    ]


def _expected(e: _Error) -> str:
    if e.detail["type"] in _NOT_A:
        return _NOT_A[e.detail["type"]]
    if e.detail["type"] == "literal_error":
        return "one of " + ", ".join(e.choices())
    return e.detail["msg"].removeprefix("Input should be ")


def _alternatives(group: list[_Error]) -> str:
    """One message for a value that no member of a union accepts."""
    parts = list(dict.fromkeys(_expected(e) for e in group))
    if "a number" in parts and "a whole number" in parts:
        parts.remove("a whole number")
    text = parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " or " + parts[-1]
    return f"{group[0].where}: {group[0].subject()} should be {text}"


def _messages(errors: list[_Error]) -> Iterable[tuple[str, Loc, bool]]:
    """Messages for all errors; members failing on a union's value itself are merged."""
    groups: dict[tuple[Any, ...], list[_Error]] = {}
    for e in _best_members(errors):
        union = e.trail.choices[-1][0] if e.trail.choices else None
        if union is not None and len(union[0]) == len(e.trail.data):
            groups.setdefault(union, []).append(e)
        else:
            yield _located(e)
    for group in groups.values():
        if len(group) == 1:
            yield _located(group[0])
        else:
            yield _alternatives(group), tuple(group[0].trail.data), group[0].trail.key


def problems_from_validation_error(
    exc: ValidationError, doc: SourceDoc, model: type[BaseModel], *, root: str = "protocol"
) -> list[Problem]:
    """One located :class:`Problem` per pydantic error, sorted by position in ``doc``.

    A value that no member of a plain (untagged) union accepts gets one problem, not one per
    member. ``root`` names the top level in messages (``protocol``, ``rig``).
    """
    errors = [_Error(d, _walk(model, d["loc"]), root) for d in exc.errors(include_url=False)]
    problems = dict.fromkeys(doc.problem(loc, msg, key) for msg, loc, key in _messages(errors))
    return sorted(problems, key=lambda p: (p.line, p.col))
