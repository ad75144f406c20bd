"""``repeat:`` blocks, expanded at load time into the flat step list the engine runs.

A block ``{repeat: {times: N, steps: [...]}}`` stands for its steps written out N times. The
expansion happens on the YAML data, before anything else reads it, so substitution, validation
at every sweep point, measure windows, the tick loop and the run's files all see an ordinary
list of steps; nothing downstream knows blocks exist. In each copy:

- ``${cycle}`` (the innermost block's cycle, 0-based) is bound: a whole ``${cycle}`` becomes
  the integer, an expression or a ``when:`` reading ``cycle`` reads the number;
- a step's id ``ID`` becomes ``ID.K`` (``grasp.0``, ``grasp.1``); in nested blocks the outer
  cycle comes first: ``grasp.1.0`` is outer cycle 1, inner cycle 0. A measure window names one
  with ``{step: grasp, cycle: 1}`` (the same as ``{step: grasp.1}``);
- every value keeps the line and column it was written at, and messages about an expanded step
  name it as written: ``steps[2].repeat.steps[1] (ramp, cycle 1): ...``.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, replace
from typing import Any

from softgrip_lab.core.errors import Problem
from softgrip_lab.core.names import did_you_mean
from softgrip_lab.protocol.expression_nodes import Name, walk
from softgrip_lab.protocol.expressions import ExpressionError, condition, find_placeholders
from softgrip_lab.protocol.fields import CONDITION_KEY, REF, WHOLE_REF
from softgrip_lab.protocol.source import Loc, SourceDoc, StepOrigin

MAX_TIMES = 1000
MAX_EXPANDED = 1000  # the steps list's own limit: beyond it the run would be refused anyway
CYCLE = "cycle"
BLOCK_KEYS = ("times", "steps")


def is_block(item: Any) -> bool:
    """Whether a steps item is a ``repeat:`` block."""
    return isinstance(item, dict) and "repeat" in item


def has_blocks(data: Mapping[str, Any]) -> bool:
    """Whether the protocol's steps hold any ``repeat:`` block."""
    steps = data.get("steps")
    return isinstance(steps, list) and any(is_block(s) for s in steps)


@dataclass
class _Expansion:
    """What expanding one document collects: the flat steps, their positions and problems."""

    doc: SourceDoc
    steps: list[Any]
    values: dict[Loc, tuple[int, int]]
    keys: dict[Loc, tuple[int, int]]
    origins: dict[int, StepOrigin]
    problems: list[Problem]


def expand_blocks(doc: SourceDoc) -> tuple[SourceDoc, list[Problem]]:
    """The document with its ``repeat:`` blocks written out, and the blocks' problems."""
    if not has_blocks(doc.data):
        return doc, []
    out = _Expansion(doc, [], {}, {}, {}, [])
    for table, into in ((doc.value_positions, out.values), (doc.key_positions, out.keys)):
        if ("steps",) in table:
            into[("steps",)] = table[("steps",)]
    _expand(out, doc.data["steps"], ("steps",), ())
    if isinstance(doc.data.get("parameters"), dict) and CYCLE in doc.data["parameters"]:
        message = (
            "parameters.cycle: 'cycle' is reserved in a protocol with repeat: blocks "
            "(${cycle} is the block's cycle there); rename the parameter"
        )
        out.problems.append(doc.problem(("parameters", CYCLE), message, key=True))
    if len(out.steps) > MAX_EXPANDED:
        message = (
            f"steps: the repeat: blocks expand to {len(out.steps)} steps; "
            f"the limit is {MAX_EXPANDED} steps"
        )
        out.problems.append(doc.problem(("steps",), message))
    flat_values = {k: v for k, v in doc.value_positions.items() if k[:1] != ("steps",)}
    flat_keys = {k: v for k, v in doc.key_positions.items() if k[:1] != ("steps",)}
    data = {**doc.data, "steps": out.steps}
    flat = replace(
        doc,
        data=data,
        value_positions={**flat_values, **out.values},
        key_positions={**flat_keys, **out.keys},
        origins=out.origins,
    )
    return flat, out.problems


def _expand(out: _Expansion, items: list[Any], loc: Loc, cycles: tuple[int, ...]) -> None:
    """Append the steps of ``items`` (found at ``loc``) for the enclosing ``cycles``."""
    for i, item in enumerate(items):
        here = (*loc, i)
        if not is_block(item):
            _append(out, item, here, cycles)
            continue
        block = _block(out, item, here)
        if block is None:
            continue
        times, steps = block
        for k in range(times):
            _expand(out, steps, (*here, "repeat", "steps"), (*cycles, k))
            if len(out.steps) > MAX_EXPANDED:
                return


def _block(out: _Expansion, item: dict[str, Any], loc: Loc) -> tuple[int, list[Any]] | None:
    """(times, steps) of a well-formed block; its problems recorded otherwise."""
    doc, where, body = out.doc, _label(loc), item["repeat"]
    problems = list(_key_problems(doc, item, loc, where))
    if not isinstance(body, dict):
        message = f"{where}: repeat: needs a mapping {{times: N, steps: [...]}}"
        out.problems += [*problems, doc.problem((*loc, "repeat"), message)]
        return None
    times, steps = body.get("times"), body.get("steps")
    problems += _times_problems(doc, times, (*loc, "repeat"), where)
    if not isinstance(steps, list) or not steps:
        got = "is missing" if steps is None else "is empty" if steps == [] else "is not a list"
        message = f"{where}.repeat: steps {got}; a block needs at least one step"
        problems.append(doc.problem((*loc, "repeat", "steps"), message))
    out.problems += problems
    if problems:
        return None
    assert isinstance(times, int) and isinstance(steps, list)
    return times, steps


def _key_problems(doc: SourceDoc, item: dict[str, Any], loc: Loc, where: str) -> Iterator[Problem]:
    """Keys next to ``repeat:``, and keys of the block other than times and steps."""
    for key in item:
        if key != "repeat":
            message = (
                f"{where}: unknown field '{key}' next to repeat:; only repeat: {{times, steps}} "
                "goes here (put when: and id: on its steps)"
            )
            yield doc.problem((*loc, key), message, key=True)
    body = item["repeat"]
    for key in body if isinstance(body, dict) else ():
        if key not in BLOCK_KEYS:
            hint = did_you_mean(key, BLOCK_KEYS) or "; allowed: times, steps"
            message = f"{where}.repeat: unknown field '{key}'{hint}"
            yield doc.problem((*loc, "repeat", key), message, key=True)


def _times_problems(doc: SourceDoc, times: Any, loc: Loc, where: str) -> list[Problem]:
    """What is wrong with a block's ``times`` (nothing: an empty list)."""
    here = (*loc, "times")
    if times is None:
        return [doc.problem(loc, f"{where}.repeat: times is missing; how many cycles to run")]
    if isinstance(times, str) and "${" in times:
        message = (
            f"{where}.repeat.times: '{times}' must be a literal number; the number of "
            "cycles cannot be a parameter (the step list is fixed for a sweep)"
        )
    elif isinstance(times, bool):
        message = f"{where}.repeat.times = {str(times).lower()} must be a whole number"
    elif not isinstance(times, int):
        message = f"{where}.repeat.times = {times!r} must be a whole number"
    elif not 1 <= times <= MAX_TIMES:
        message = f"{where}.repeat.times = {times} must be from 1 to {MAX_TIMES} cycles"
    else:
        return []
    return [doc.problem(here, message)]


def _append(out: _Expansion, item: Any, loc: Loc, cycles: tuple[int, ...]) -> None:
    """Append one step (a copy for these cycles) and the positions of everything in it."""
    j = len(out.steps)
    _copy_positions(out, out.doc.value_positions, out.doc.key_positions, loc, ("steps", j))
    out.origins[j] = StepOrigin(_label(loc), cycles)
    if not cycles:
        out.steps.append(item)
        return
    step = _bind(item, cycles[-1])
    if isinstance(step, dict) and isinstance(step.get("id"), str):
        step = {**step, "id": step["id"] + "".join(f".{c}" for c in cycles)}
    out.steps.append(step)


def _copy_positions(out: _Expansion, values: Mapping, keys: Mapping, src: Loc, dst: Loc) -> None:
    """Where everything below ``src`` was written, now found below ``dst``."""
    n = len(src)
    for table, into in ((values, out.values), (keys, out.keys)):
        for k, pos in table.items():
            if k[:n] == src:
                into[(*dst, *k[n:])] = pos


def _label(loc: Loc) -> str:
    """``steps[2].repeat.steps[1]`` for ``("steps", 2, "repeat", "steps", 1)``."""
    out = ""
    for elem in loc:
        out += f"[{elem}]" if isinstance(elem, int) else (f".{elem}" if out else str(elem))
    return out


# --- binding ${cycle} --------------------------------------------------------------------------


def _bind(node: Any, k: int, key: str | None = None) -> Any:
    """``node`` with the name ``cycle`` bound to ``k`` in its ``${...}`` and its ``when:``."""
    if isinstance(node, dict):
        return {name: _bind(v, k, name) for name, v in node.items()}
    if isinstance(node, list):
        return [_bind(v, k) for v in node]
    if not isinstance(node, str) or (CYCLE not in node):
        return node
    whole = WHOLE_REF.match(node)
    if whole and whole.group(1) == CYCLE and key != CONDITION_KEY:
        return k
    text = REF.sub(lambda m: str(k) if m.group(1) == CYCLE else m.group(0), node)
    if key == CONDITION_KEY:
        return _bind_names(text, k, is_when=True)
    return _bind_names(text, k, is_when=False) if "${" in text else text


def _bind_names(text: str, k: int, is_when: bool) -> str:
    """``text`` with each expression name ``cycle`` replaced by ``k``, padded to the same width
    so that columns in later messages still point into what the author wrote."""
    try:
        exprs = [condition(text, "")] if is_when else [e for _, _, e in find_placeholders(text, "")]
    except ExpressionError:
        return text  # reported, located, when the field is validated
    spots = sorted(
        n.pos for e in exprs for n in walk(e.root) if isinstance(n, Name) and n.id == CYCLE
    )
    value = str(k).rjust(len(CYCLE))
    for pos in reversed(spots):
        text = text[:pos] + value + text[pos + len(CYCLE) :]
    return text


def cycle_text(cycles: tuple[int, ...]) -> str:
    """``1`` or, nested, ``1.0`` (outer first), as step ids and messages write it."""
    return ".".join(map(str, cycles))


_STEP_REF = re.compile(r"steps\[(\d+)\](?: \(([^)]*)\))?")


def relabel(message: str, origins: Mapping[int, StepOrigin], cycle: bool = True) -> str:
    """``message`` with every expanded ``steps[j] (kind)`` named as written in the file."""

    def one(m: re.Match[str]) -> str:
        origin = origins.get(int(m.group(1)))
        if origin is None:
            return m.group(0)
        parts = [m.group(2)] if m.group(2) else []
        if cycle and origin.cycles:
            parts.append(f"cycle {cycle_text(origin.cycles)}")
        return origin.label + (f" ({', '.join(parts)})" if parts else "")

    return _STEP_REF.sub(one, message)


def relabel_problems(problems: list[Problem], origins: Mapping[int, StepOrigin]) -> list[Problem]:
    """Problems of expanded steps named as written; one that every cycle of a block shares is
    reported once, without a cycle."""
    if not origins:
        return problems
    counts: dict[tuple, int] = {}
    for p in problems:
        key = (p.line, p.col, relabel(p.message, origins, cycle=False))
        counts[key] = counts.get(key, 0) + 1
    out: dict[Problem, None] = {}
    for p in problems:
        plain = relabel(p.message, origins, cycle=False)
        shared = counts[(p.line, p.col, plain)] > 1
        message = plain if shared else relabel(p.message, origins)
        out[Problem(p.path, p.line, p.col, message)] = None
    return list(out)
