"""The twin parameters a fit adjusts: named by their rig-file path (``sim.plate_friction``,
``sim.fingers.F1.bending_stiffness_Nmm_per_deg``), bounded by their declarations in
:mod:`softgrip_lab.sim.params`, read from and written into a :class:`SimParams`."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.core.names import FINGERS
from softgrip_lab.sim.params import SimFingerParams, SimParams


@dataclass(frozen=True)
class FitParameter:
    """One fitted parameter: its path, unit and the bounds its declaration gives."""

    path: str
    """``sim.<field>`` or ``sim.fingers.<F1|F2>.<field>``."""
    finger: str | None
    field: str
    unit: str
    lower: float
    upper: float

    def get(self, sim: SimParams) -> float:
        """The parameter's value in ``sim``."""
        owner: BaseModel = sim.fingers[self.finger] if self.finger else sim  # type: ignore[index]
        return float(getattr(owner, self.field))

    def set(self, sim: SimParams, value: float) -> SimParams:
        """A copy of ``sim`` with the parameter at ``value``."""
        if self.finger is None:
            return sim.model_copy(update={self.field: value})
        fingers = dict(sim.fingers)
        fingers[self.finger] = fingers[self.finger].model_copy(update={self.field: value})  # type: ignore[index]
        return sim.model_copy(update={"fingers": fingers})


def with_values(sim: SimParams, params: Iterable[FitParameter], x: Iterable[float]) -> SimParams:
    """``sim`` with each parameter at its value in ``x``."""
    for p, value in zip(params, x):
        sim = p.set(sim, float(value))
    return sim


def parse_parameters(names: Iterable[str]) -> list[FitParameter]:
    """The parameters named (each once); a ConfigError naming the bad one and what exists."""
    out: list[FitParameter] = []
    for name in names:
        p = parse_parameter(name.strip())
        if any(q.path == p.path for q in out):
            raise ConfigError(f"--params: {p.path} is named twice")
        out.append(p)
    if not out:
        raise ConfigError("--params: name at least one twin parameter (sim.<name>)")
    return out


def parse_parameter(name: str) -> FitParameter:
    """One ``sim.`` path as a :class:`FitParameter`."""
    parts = name.split(".")
    if parts[0] != "sim" or len(parts) not in (2, 4) or (len(parts) == 4 and parts[1] != "fingers"):
        raise ConfigError(
            f"--params {name}: a twin parameter is sim.<name> or sim.fingers.<F1|F2>.<name> "
            "(the rig file's sim: section)"
        )
    if len(parts) == 2:
        return _parameter(name, None, parts[1], SimParams.model_fields)
    if parts[2] not in FINGERS:
        raise ConfigError(
            f"--params {name}: no finger '{parts[2]}' (fingers: {', '.join(FINGERS)})"
        )
    return _parameter(name, parts[2], parts[3], SimFingerParams.model_fields)


def _parameter(
    name: str, finger: str | None, field: str, fields: dict[str, FieldInfo]
) -> FitParameter:
    """The parameter ``field`` of ``fields`` with its unit and bounds; refused unless a number."""
    info = fields.get(field)
    if info is None or info.annotation is not float:
        numbers = sorted(k for k, v in fields.items() if v.annotation is float)
        raise ConfigError(
            f"--params {name}: '{field}' is not a numeric twin parameter here; "
            f"the numeric ones: {', '.join(numbers)}"
        )
    lower, upper = _bounds(info)
    extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
    return FitParameter(name, finger, field, str(extra.get("unit", "")), lower, upper)


def _bounds(info: FieldInfo) -> tuple[float, float]:
    """The declared bounds (ge/gt, le/lt); a strict bound becomes the nearest number inside."""
    lower, upper = -math.inf, math.inf
    for m in info.metadata:
        if isinstance(m, annotated_types.Ge):
            lower = float(m.ge)  # type: ignore[arg-type]
        elif isinstance(m, annotated_types.Gt):
            lower = math.nextafter(float(m.gt), math.inf)  # type: ignore[arg-type]
        elif isinstance(m, annotated_types.Le):
            upper = float(m.le)  # type: ignore[arg-type]
        elif isinstance(m, annotated_types.Lt):
            upper = math.nextafter(float(m.lt), -math.inf)  # type: ignore[arg-type]
    return lower, upper
