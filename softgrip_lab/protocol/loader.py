"""Load a protocol file: YAML with positions -> parameters substituted -> validated models.

Every problem found is reported at once, located at its YAML node; nothing is run before the
whole protocol (at its defaults and at every sweep point) has validated.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from softgrip_lab.core.errors import ConfigError, Problem, ValidationFailed
from softgrip_lab.core.names import did_you_mean
from softgrip_lab.core.strict import bool_message, bools_in
from softgrip_lab.core.userfile import read_user_text
from softgrip_lab.protocol.blocks import expand_blocks, relabel_problems
from softgrip_lab.protocol.checks import semantic_problems
from softgrip_lab.protocol.conditions import (
    CYCLE_HINT,
    condition_problems,
    expression_problem,
    holds,
)
from softgrip_lab.protocol.messages import problems_from_validation_error
from softgrip_lab.protocol.models import ProtocolBase, protocol_model
from softgrip_lab.protocol.points import UNSUBSTITUTED, part_type, point_problems, variants
from softgrip_lab.protocol.points import substitute as _substitute
from softgrip_lab.protocol.source import SourceDoc, load_yaml
from softgrip_lab.protocol.sweep_checks import shape_problems
from softgrip_lab.protocol.sweep_space import Kind, SweepSpace
from softgrip_lab.protocol.sweeps import (
    count_problems,
    declared_swept,
    grid_problems,
    name_problems,
    reserved_columns,
    sweep_space,
)
from softgrip_lab.protocol.vary import vary_problems

MAX_TRIALS = 100_000
MAX_SET_CHARS = 200


@dataclass(frozen=True)
class TrialPoint:
    """One trial of a sweep: its index, grid point, repeat, the swept values and, with a
    ``vary:`` section, its sample and the values drawn for it (in the protocol's terms: with
    ``apply: add`` or ``scale`` an offset or a factor; :mod:`softgrip_lab.trial.draws` applies
    them)."""

    index: int
    point: int
    repeat: int
    values: dict[str, Any]
    varied: dict[str, float] = field(default_factory=dict)
    sample: int = 0


def parse_overrides(pairs: Sequence[str]) -> dict[str, Any]:
    """``["mu=3", "slope=2.5"]`` -> ``{"mu": 3, "slope": 2.5}``, values read as YAML scalars."""
    out: dict[str, Any] = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep or not name.strip():
            raise ConfigError(f"--set {pair[:60]!r}: expected NAME=VALUE")
        if len(text) > MAX_SET_CHARS:  # a 5000-digit number is no parameter value
            raise ConfigError(
                f"--set {name.strip()[:60]}: the value is {len(text)} characters "
                f"long; the limit is {MAX_SET_CHARS} characters"
            )
        try:
            value = yaml.safe_load(text) if text.strip() else ""
        except (yaml.YAMLError, ValueError) as exc:
            raise ConfigError(f"--set {pair!r}: the value is not a YAML scalar") from exc
        if not isinstance(value, (int, float, str, bool)):
            raise ConfigError(f"--set {pair!r}: the value must be a number, string or boolean")
        out[name.strip()] = value
    return out


@dataclass
class LoadedProtocol:
    """A validated protocol: its source, its parameters after overrides, and its trials."""

    path: str
    text: str
    doc: SourceDoc
    parameters: dict[str, Any]
    space: SweepSpace
    """The sweep's points (grid x zip x points), without the pinned parameters."""
    repeats: int
    model: ProtocolBase = field(repr=False)
    pinned: dict[str, Any] = field(default_factory=dict)
    """Swept parameters pinned to one value by an override (still reported per trial)."""

    @cached_property
    def grid(self) -> dict[str, list[Any]]:
        """Each swept parameter's values point by point within its part of the sweep (a grid
        parameter's values, a zipped list, a listed parameter at each listed point)."""
        return self.space.columns

    @property
    def swept_names(self) -> list[str]:
        """Every parameter the protocol sweeps, pinned ones included, in declaration order
        (the grid's, the zip's, then the listed points')."""
        return [n for n in declared_swept(self.model) if n in self.grid or n in self.pinned]

    @property
    def name(self) -> str:
        """The protocol's name."""
        return self.model.name

    @property
    def sha256(self) -> str:
        """sha256 of the protocol file's text, as loaded."""
        return hashlib.sha256(self.text.encode()).hexdigest()

    def points(self) -> list[dict[str, Any]]:
        """The sweep points, grid outermost, then the zip, then the listed points (one empty
        point when nothing is swept)."""
        names = self.swept_names
        return [{n: {**self.pinned, **p}[n] for n in names} for p in self.space.points()]

    @property
    def varied_names(self) -> list[str]:
        """The parameters the ``vary:`` section draws, in declaration order."""
        return list(self.model.vary.parameters) if self.model.vary else []

    @property
    def samples(self) -> int:
        """Draws per sweep point (1 without a ``vary:`` section)."""
        return self.model.vary.samples if self.model.vary else 1

    def trials(self, seed: int = 0) -> Iterator[TrialPoint]:
        """Every trial, point-major: grid point 0's samples, each with all its repeats, then
        point 1, ...; ``seed`` (the run's) seeds the draws unless ``vary.seed`` is given."""
        vary, index = self.model.vary, 0
        for p, values in enumerate(self.points()):
            for s in range(self.samples):
                varied = vary.draw(p, s, seed) if vary else {}
                for r in range(self.repeats):
                    yield TrialPoint(index, p, r, values, varied, s)
                    index += 1

    @property
    def n_trials(self) -> int:
        """How many trials the sweep has: points x samples x repeats."""
        return len(self.space) * self.repeats * self.samples

    def resolve(self, values: Mapping[str, Any] | None = None) -> ProtocolBase:
        """The protocol with parameters (defaults, overrides, then ``values``) substituted."""
        every = {**self.parameters, **(values or {})}
        model, problems = _validate(self.doc, every)
        if problems:
            raise ValidationFailed(relabel_problems(problems, self.doc.origins))
        assert model is not None
        for j, step in enumerate(model.steps):  # type: ignore[attr-defined]
            origin = self.doc.origins.get(j)
            step.place(not holds(step.when, every), origin.cycles if origin else ())
        return model

    def variants(self, loc: tuple[str | int, ...]) -> Iterator[tuple[dict[str, Any], Any]]:
        """(swept values, validated value) of each distinct resolution of one part of the
        protocol (``("limits",)``, ``("steps", 2)``, ``("object",)``) over the whole sweep:
        each combination of the swept values the part references, once."""
        return variants(self.doc.data, protocol_model(), loc, self.parameters, self.space)

    def resolved_yaml(self) -> str:
        """The protocol as run, as YAML (protocol.yaml): overrides applied, fixed parameters
        substituted; references to swept parameters stay, resolved per trial from the grid."""
        fixed = {k: v for k, v in self.parameters.items() if k not in self.grid}
        data = {k: v for k, v in self.doc.data.items() if k not in UNSUBSTITUTED}
        data = _substitute(data, fixed, (), [])
        out: dict[str, Any] = {"name": data.pop("name", self.name)}
        out["parameters"] = dict(self.parameters)
        if self.grid or self.repeats > 1:
            sweep: dict[str, Any] = {"grid": self.space.section("grid")}
            kinds: tuple[Kind, ...] = ("zip", "points")
            for kind in kinds:
                if any(b.kind == kind for b in self.space.blocks):
                    sweep[kind] = self.space.section(kind)
            out["sweep"] = {**sweep, "repeats": self.repeats}
        out.update(data)
        return yaml.safe_dump(out, sort_keys=False, allow_unicode=True)


def _validate(
    doc: SourceDoc, values: Mapping[str, Any]
) -> tuple[ProtocolBase | None, list[Problem]]:
    """Substitute ``values`` and validate; returns the model or the located problems."""
    unknown: list = []
    data = {
        k: (v if k in UNSUBSTITUTED else _substitute(v, values, (k,), unknown))
        for k, v in doc.data.items()
    }
    problems = [
        _unknown_ref(doc, path, what, values)
        if isinstance(what, str)
        else expression_problem(doc, path, what)
        for path, what in unknown
    ]
    model_cls = protocol_model()
    bools = list(bools_in(model_cls, data))
    problems += [doc.problem(loc, bool_message(loc, data)) for loc in bools]
    try:
        model = model_cls.model_validate(data)
    except ValidationError as exc:
        # a field holding an unknown ${ref} or a boolean already has its problem: drop the
        # follow-on one (``false`` read as 0 is below a minimum)
        bad = {doc.locate(path) for path, _ in unknown} | {doc.locate(loc) for loc in bools}
        found = problems_from_validation_error(exc, doc, model_cls)
        return None, problems + [p for p in found if (p.line, p.col) not in bad]
    return (model if not problems else None), problems


def _unknown_ref(doc: SourceDoc, path: tuple, name: str, values: Mapping[str, Any]) -> Problem:
    """A located problem for ``${name}`` naming no declared parameter."""
    line, col = doc.locate(path)
    hint = did_you_mean(name, values) or (
        "; declare it under parameters:" if values else "; the protocol declares no parameters"
    )
    if name == "cycle":
        hint = CYCLE_HINT
    return Problem(doc.path, line, col, f"unknown parameter '${{{name}}}'{hint}")


def _draft(doc: SourceDoc, values: Mapping[str, Any]) -> ProtocolBase:
    """A best-effort model of an invalid protocol: each top-level section that validates on its
    own, the default for the others (so that the rig's gates can still check what is valid)."""
    model_cls = protocol_model()
    fields: dict[str, Any] = {}
    for key in model_cls.model_fields:
        if key in doc.data:
            value = _draft_section(doc, model_cls, key, values)
            if value is not None:
                fields[key] = value
    if not isinstance(fields.get("steps"), list):
        fields["steps"] = []
    return model_cls.model_construct(**fields)


def _draft_section(doc: SourceDoc, model_cls: type, key: str, values: Mapping[str, Any]) -> Any:
    """Section ``key`` validated on its own, without its booleans given as numbers (pydantic
    would read them as 1 or 0: ``K_t: true`` is no gain of 1); None when it does not validate."""
    adapter, tp = part_type(model_cls, (key,))
    data = _substitute(doc.data[key], values, (key,), [])
    for loc in sorted(bools_in(tp, data), reverse=True):  # list items from the end
        if not loc:
            return None
        holder = data
        for elem in loc[:-1]:
            holder = holder[elem]
        del holder[loc[-1]]
    try:
        return adapter.validate_python(data)
    except ValidationError:
        return None


def _inspect(
    text: str, path: str, overrides: Mapping[str, Any]
) -> tuple[LoadedProtocol, list[Problem]]:
    """The protocol (a draft when invalid) and every problem of it, in one pass."""
    doc, blocks = expand_blocks(load_yaml(text, path))  # repeat: blocks written out
    raw = doc.data.get("parameters")
    declared: dict[str, Any] = raw if isinstance(raw, dict) else {}
    for name in overrides:
        if name not in declared:
            hint = did_you_mean(name, declared) or f"; declared: {', '.join(declared) or 'none'}"
            raise ConfigError(f"--set {name}: unknown parameter '{name}'{hint}")
    params = {**declared, **overrides}
    model, problems = _validate(doc, params)
    problems += semantic_problems(doc) + condition_problems(doc, params)
    base = model if model is not None else _draft(doc, params)
    swept = [n for n in declared_swept(base) if n not in overrides]
    if model is not None or "object" not in doc.data or base.object is not None:
        # (an invalid object: would read as "the protocol has no object" to vary)
        problems += vary_problems(doc, base, swept)
    problems += name_problems(doc)
    shaped = shape_problems(doc, reserved_columns(doc.data))
    counted = [] if shaped else count_problems(doc, base, overrides, MAX_TRIALS)
    problems += shaped + counted
    space = SweepSpace() if shaped or counted else sweep_space(base, overrides, MAX_TRIALS)
    problems += grid_problems(doc, base, space.section("grid"))
    repeats = base.sweep.repeats if base.sweep else 1
    pinned = {k: v for k, v in overrides.items() if k in declared_swept(base)}
    loaded = LoadedProtocol(path, text, doc, params, space, repeats, base, pinned)
    if space.names:
        problems += point_problems(
            doc, protocol_model(), params, space, lambda values: _validate(doc, values)[1]
        )
    # the blocks' own problems name them as written already; the others name flat steps
    if blocks:  # a bad block writes out no steps: the list's own problems follow from it
        here = doc.locate(("steps",))
        problems = [p for p in problems if (p.line, p.col) != here]
    problems = blocks + relabel_problems(list(dict.fromkeys(problems)), doc.origins)
    return loaded, sorted(problems, key=lambda p: (p.line, p.col))


def load_protocol_text(
    text: str, path: str = "<protocol>", overrides: Mapping[str, Any] | None = None
) -> LoadedProtocol:
    """Validate protocol text; raise :class:`ValidationFailed` with every located problem (the
    exception's ``draft`` holds what could be built, for the rig's gates: see :func:`draft_of`)."""
    loaded, problems = _inspect(text, path, dict(overrides or {}))
    if problems:
        exc = ValidationFailed(problems)
        exc.draft = loaded  # type: ignore[attr-defined]
        raise exc
    return loaded


def draft_of(exc: ValidationFailed) -> LoadedProtocol | None:
    """The best-effort protocol of a failed load (its invalid sections left at their defaults),
    or None when the file could not even be read as YAML."""
    return getattr(exc, "draft", None)


def load_protocol(path: str | Path, overrides: Mapping[str, Any] | None = None) -> LoadedProtocol:
    """Read and validate a protocol file."""
    text = read_user_text(path, "protocol file")
    return load_protocol_text(text, str(path), overrides)
