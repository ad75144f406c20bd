"""Load a protocol file: YAML with positions -> parameters substituted -> validated models.

Every problem found is reported at once, located at its YAML node; nothing is run before the
whole protocol (at its defaults and at every sweep point) has validated.
"""

from __future__ import annotations

import hashlib
import itertools
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from softgrip_lab.errors import ConfigError, Problem, ValidationFailed
from softgrip_lab.protocol.checks import semantic_problems
from softgrip_lab.protocol.messages import did_you_mean, problems_from_validation_error
from softgrip_lab.protocol.models import ProtocolBase, SweepRange, protocol_model
from softgrip_lab.protocol.source import SourceDoc, load_yaml
from softgrip_lab.protocol.vary import vary_problems
from softgrip_lab.userfile import read_user_text

REF = re.compile(r"\$\{\s*([A-Za-z_][A-Za-z0-9_]*)\s*\}")
WHOLE_REF = re.compile(r"^\$\{\s*([A-Za-z_][A-Za-z0-9_]*)\s*\}$")
UNSUBSTITUTED = frozenset({"parameters", "sweep"})
MAX_TRIALS = 100_000
MAX_SET_CHARS = 1000
"""Longest ``--set NAME=VALUE`` accepted (characters)."""
MAX_POINTS_CHECKED = 2_000


@dataclass(frozen=True)
class TrialPoint:
    """One trial of a sweep: its index, grid point, repeat, the swept values and, with a
    ``vary:`` section, its sample and the values drawn for it (in the protocol's terms: with
    ``apply: add`` or ``scale`` an offset or a factor; :mod:`softgrip_lab.engine.vary` applies
    them)."""

    index: int
    point: int
    repeat: int
    values: dict[str, Any]
    varied: dict[str, float] = field(default_factory=dict)
    sample: int = 0


def _substitute(node: Any, values: Mapping[str, Any], path: tuple, out: list) -> Any:
    """Replace ``${name}`` references below ``node``; unknown names are collected in ``out``."""
    if isinstance(node, dict):
        return {k: _substitute(v, values, (*path, k), out) for k, v in node.items()}
    if isinstance(node, list):
        return [_substitute(v, values, (*path, i), out) for i, v in enumerate(node)]
    if not isinstance(node, str) or "${" not in node:
        return node
    for name in REF.findall(node):
        if name not in values:
            out.append((path, name))
    whole = WHOLE_REF.match(node)
    if whole:
        return values.get(whole.group(1), node)
    return REF.sub(lambda m: str(values.get(m.group(1), m.group(0))), node)


def parse_overrides(pairs: Sequence[str]) -> dict[str, Any]:
    """``["mu=3", "slope=2.5"]`` -> ``{"mu": 3, "slope": 2.5}``, values read as YAML scalars."""
    out: dict[str, Any] = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep or not name.strip():
            raise ConfigError(f"--set {pair[:60]!r}: expected NAME=VALUE")
        if len(pair) > MAX_SET_CHARS:  # a 5000-digit number must not reach the YAML reader
            raise ConfigError(f"--set {pair[:40]!r}...: {len(pair)} characters; the limit is "
                              f"{MAX_SET_CHARS}")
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
    grid: dict[str, list[Any]]
    repeats: int
    model: ProtocolBase = field(repr=False)
    pinned: dict[str, Any] = field(default_factory=dict)
    """Swept parameters pinned to one value by an override (still reported per trial)."""

    @property
    def swept_names(self) -> list[str]:
        """Every parameter the protocol sweeps, pinned ones included, in declaration order."""
        declared = self.model.sweep.grid if self.model.sweep else {}
        return [n for n in declared if n in self.grid or n in self.pinned]

    @property
    def name(self) -> str:
        """The protocol's name."""
        return self.model.name

    @property
    def sha256(self) -> str:
        """sha256 of the protocol file's text, as loaded."""
        return hashlib.sha256(self.text.encode()).hexdigest()

    def points(self) -> list[dict[str, Any]]:
        """The grid points of the sweep (one empty point when nothing is swept)."""
        names = list(self.grid)
        combos = itertools.product(*self.grid.values())
        return [{n: {**self.pinned, **dict(zip(names, c))}[n] for n in self.swept_names}
                for c in combos]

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
        n = self.repeats * self.samples
        for values in self.grid.values():
            n *= len(values)
        return n

    def resolve(self, values: Mapping[str, Any] | None = None) -> ProtocolBase:
        """The protocol with parameters (defaults, overrides, then ``values``) substituted."""
        model, problems = _validate(self.doc, {**self.parameters, **(values or {})})
        if problems:
            raise ValidationFailed(problems)
        return model  # type: ignore[return-value]

    def resolved_yaml(self) -> str:
        """The protocol as run, as YAML (protocol.yaml): overrides applied, fixed parameters
        substituted; references to swept parameters stay, resolved per trial from the grid."""
        fixed = {k: v for k, v in self.parameters.items() if k not in self.grid}
        data = {k: v for k, v in self.doc.data.items() if k not in UNSUBSTITUTED}
        data = _substitute(data, fixed, (), [])
        out: dict[str, Any] = {"name": data.pop("name", self.name)}
        out["parameters"] = dict(self.parameters)
        if self.grid or self.repeats > 1:
            out["sweep"] = {"grid": dict(self.grid), "repeats": self.repeats}
        out.update(data)
        return yaml.safe_dump(out, sort_keys=False, allow_unicode=True)


def _validate(doc: SourceDoc, values: Mapping[str, Any]) -> tuple[ProtocolBase | None, list[Problem]]:
    """Substitute ``values`` and validate; returns the model or the located problems."""
    unknown: list = []
    data = {
        k: (v if k in UNSUBSTITUTED else _substitute(v, values, (k,), unknown))
        for k, v in doc.data.items()
    }
    problems = [_unknown_ref(doc, path, name, values) for path, name in unknown]
    model_cls = protocol_model()
    try:
        model = model_cls.model_validate(data)
    except ValidationError as exc:
        # a field holding an unknown ${ref} already has its problem: drop the follow-on one
        bad = {doc.locate(path) for path, _ in unknown}
        found = problems_from_validation_error(exc, doc, model_cls)
        return None, problems + [p for p in found if (p.line, p.col) not in bad]
    return (model if not problems else None), problems


def _unknown_ref(doc: SourceDoc, path: tuple, name: str, values: Mapping[str, Any]) -> Problem:
    """A located problem for ``${name}`` naming no declared parameter."""
    line, col = doc.locate(path)
    hint = did_you_mean(name, values) or (
        "; declare it under parameters:" if values else "; the protocol declares no parameters"
    )
    return Problem(doc.path, line, col, f"unknown parameter '${{{name}}}'{hint}")


def _grid(model: ProtocolBase, pinned: Mapping[str, Any]) -> dict[str, list[Any]]:
    """The sweep grid as value lists, without the parameters pinned by ``--set``."""
    if model.sweep is None:
        return {}
    grid = {}
    for name, spec in model.sweep.grid.items():
        if name not in pinned:
            grid[name] = spec.values() if isinstance(spec, SweepRange) else list(spec)
    return grid


def _check_points(doc: SourceDoc, loaded: LoadedProtocol) -> list[Problem]:
    """Validate the protocol at every grid point (up to a bound); tag problems with the point."""
    found: dict[str, Problem] = {}
    for values in itertools.islice(loaded.points(), MAX_POINTS_CHECKED):
        _, problems = _validate(doc, {**loaded.parameters, **values})
        shown = ", ".join(f"{k} = {v}" for k, v in values.items())
        for p in problems:
            found.setdefault(str(p), Problem(p.path, p.line, p.col, f"{p.message} (at {shown})"))
    return list(found.values())


def _too_many(doc: SourceDoc, loaded: LoadedProtocol) -> Problem:
    """The problem of a sweep (times the vary samples) over :data:`MAX_TRIALS` trials."""
    n = loaded.n_trials
    if loaded.model.vary is None:
        return doc.problem(("sweep",), f"sweep: {n} trials exceed the limit of {MAX_TRIALS} trials")
    points = n // (loaded.samples * loaded.repeats)
    return doc.problem(("vary", "samples"), f"vary.samples: {points} point(s) x {loaded.samples} "
                       f"samples x {loaded.repeats} repeat(s) = {n} trials exceed the limit of "
                       f"{MAX_TRIALS} trials")


def load_protocol_text(
    text: str, path: str = "<protocol>", overrides: Mapping[str, Any] | None = None
) -> LoadedProtocol:
    """Validate protocol text; raise :class:`ValidationFailed` with every located problem."""
    doc = load_yaml(text, path)
    declared = doc.data.get("parameters") if isinstance(doc.data.get("parameters"), dict) else {}
    overrides = dict(overrides or {})
    for name in overrides:
        if name not in declared:
            hint = did_you_mean(name, declared) or f"; declared: {', '.join(declared) or 'none'}"
            raise ConfigError(f"--set {name}: unknown parameter '{name}'{hint}")
    params = {**declared, **overrides}
    model, problems = _validate(doc, params)
    problems += semantic_problems(doc)
    if model is not None:
        swept = model.sweep.grid if model.sweep else {}
        problems += vary_problems(doc, model, [n for n in swept if n not in overrides])
    if problems or model is None:
        raise ValidationFailed(sorted(problems, key=lambda p: (p.line, p.col)))
    grid = _grid(model, overrides)
    repeats = model.sweep.repeats if model.sweep else 1
    pinned = {k: v for k, v in overrides.items() if model.sweep and k in model.sweep.grid}
    loaded = LoadedProtocol(path, text, doc, params, grid, repeats, model, pinned)
    if loaded.n_trials > MAX_TRIALS:
        raise ValidationFailed([_too_many(doc, loaded)])
    problems = _check_points(doc, loaded) if grid else []
    if problems:
        raise ValidationFailed(sorted(problems, key=lambda p: (p.line, p.col)))
    return loaded


def load_protocol(path: str | Path, overrides: Mapping[str, Any] | None = None) -> LoadedProtocol:
    """Read and validate a protocol file."""
    text = read_user_text(path, "protocol file")
    return load_protocol_text(text, str(path), overrides)
