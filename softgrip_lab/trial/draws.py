"""A trial's drawn values (the protocol's ``vary:`` section) applied to the rig and the protocol.

``apply: set`` replaces a field, ``add`` adds the draw to the rig's (or the protocol's) value,
``scale`` multiplies it. The result never leaves the field's limits: :func:`variation_problems`
refuses, before the run, a distribution with more than ``TAIL`` (1e-6) of its draws beyond them,
and :func:`apply_variation` clips the rarer draws that still land there.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.protocol.loader import LoadedProtocol
from softgrip_lab.protocol.models import ProtocolBase
from softgrip_lab.protocol.vary import TAIL, Target, Vary, find_target
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.sim.params import SimFingerParams, SimParams

_VERB = {"add": "added to", "scale": "times"}


def _vary(protocol: ProtocolBase) -> Vary:
    if protocol.vary is None:
        raise ConfigError("the protocol has no vary: section; there is nothing to apply")
    return protocol.vary


def value_of(rig: RigFile, protocol: ProtocolBase, target: Target) -> float:
    """The current value of ``target`` in the rig (``sim.*``) or the protocol (``object.*``)."""
    keys = target.keys
    if keys[0] == "object":
        if protocol.object is None:
            raise ConfigError(f"vary: {target.path}: the protocol has no object: to vary")
        return float(getattr(protocol.object, keys[1]))
    holder: Any = rig.sim.fingers[keys[2]] if keys[1] == "fingers" else rig.sim  # type: ignore[index]
    return float(getattr(holder, keys[-1]))


def _combine(apply: str, base: float, drawn: float) -> float:
    """The value a draw gives: the draw itself, base + draw, or base * draw."""
    return drawn if apply == "set" else base + drawn if apply == "add" else base * drawn


def _with_sim(sim: SimParams, updates: Mapping[tuple[str, ...], float]) -> SimParams:
    """``sim`` with the updated fields, validated again (twin fields and each finger's)."""
    top = {k[1]: v for k, v in updates.items() if len(k) == 2}
    fingers = dict(sim.fingers)
    for finger in {k[2] for k in updates if len(k) == 4}:
        mine = {k[3]: v for k, v in updates.items() if len(k) == 4 and k[2] == finger}
        fingers[finger] = SimFingerParams.model_validate(  # type: ignore[index]
            {**sim.fingers[finger].model_dump(), **mine}  # type: ignore[index]
        )
    return SimParams.model_validate(
        {**sim.model_dump(exclude={"fingers"}), **top, "fingers": fingers}
    )


def apply_variation(
    rig: RigFile, protocol: ProtocolBase, varied: Mapping[str, float]
) -> tuple[RigFile, ProtocolBase]:
    """Copies of ``rig`` and ``protocol`` (resolved at the trial's sweep point) with one trial's
    draws (:attr:`TrialPoint.varied`) set; the inputs are not changed. Values beyond a field's
    limits (at most 1e-6 of the draws of an accepted distribution) are clipped to the limit."""
    if not varied:
        return rig, protocol
    vary = _vary(protocol)
    sim: dict[tuple[str, ...], float] = {}
    obj: dict[str, float] = {}
    for name, drawn in varied.items():
        dist = vary.parameters.get(name)
        if dist is None:
            raise ConfigError(f"vary: '{name}' is not a parameter of the protocol's vary: section")
        target = find_target(name)
        value = target.clip(_combine(dist.apply, value_of(rig, protocol, target), float(drawn)))
        if target.keys[0] == "object":
            obj[target.keys[1]] = value
        else:
            sim[target.keys] = value
    try:
        if sim:
            rig = rig.model_copy(update={"sim": _with_sim(rig.sim, sim)})
        if obj:
            spec = protocol.object
            new = type(spec).model_validate({**spec.model_dump(), **obj})  # type: ignore[union-attr]
            protocol = protocol.model_copy(update={"object": new})
    except ValidationError as exc:  # clipping keeps fields valid; a cross-field rule may not
        raise ConfigError(
            f"vary: the drawn values {dict(varied)} make an invalid rig: {exc}"
        ) from exc
    return rig, protocol


def varied_values(rig: RigFile, protocol: ProtocolBase) -> dict[str, float]:
    """The values the trial runs with, per varied path (for summary.csv), read from the copies
    :func:`apply_variation` returned."""
    if protocol.vary is None:
        return {}
    return {name: value_of(rig, protocol, find_target(name)) for name in protocol.vary.parameters}


# -- before the run ---------------------------------------------------------------------------


def _limits_in_draw_space(apply: str, base: float, target: Target) -> tuple[float, float] | None:
    """The draws that keep ``base`` (added to or scaled) inside the target's limits."""
    if apply == "add":
        return target.low - base, target.high - base
    if base == 0.0:
        return None
    lo, hi = target.low / base, target.high / base
    return (lo, hi) if base > 0 else (hi, lo)


def _relative_problem(name: str, dist: Any, base: float, target: Target, where: str) -> str | None:
    """Why a relative (add, scale) draw does not fit the target's limits at ``base``."""
    unit = "" if target.unit == "1" else f" {target.unit}"
    bounds = _limits_in_draw_space(dist.apply, base, target)
    if bounds is None:
        return (
            f"vary.parameters.{name}: apply: scale on {where}'s {target.path} = 0 gives 0 "
            "every time; use apply: add or set"
        )
    beyond = 1.0 - dist.mass(*bounds)
    if beyond <= TAIL:
        return None
    return (
        f"vary.parameters.{name}: {100 * beyond:.3g} % of the draws of {dist} "
        f"{_VERB[dist.apply]} {where}'s {target.path} = {base:g}{unit} fall outside its "
        f"limits {target.low:g}..{target.high:g}{unit}; narrow or truncate the distribution"
    )


def _has_twin(rig: RigFile) -> bool:
    return any(spec.driver == "sim" for _, spec in rig.devices)


def variation_problems(rig: RigFile, loaded: LoadedProtocol) -> list[str]:
    """What makes the protocol's ``vary:`` section unusable with ``rig`` (empty: fine): no
    simulated device to vary, or relative draws leaving a field's limits at the rig's value (at
    the protocol's object, at every sweep point)."""
    vary = loaded.model.vary
    if vary is None:
        return []
    if not _has_twin(rig):
        return [
            (
                f"vary: draws parameters of the digital twin, but rig '{rig.name}' has no "
                "simulated device (driver: sim); run the robustness study on a simulated rig"
            )
        ]
    found: list[str] = []
    relative = {n: d for n, d in vary.parameters.items() if d.apply != "set"}
    objects = loaded.variants(("object",)) if relative else ()
    for _, obj in objects:  # every distinct object of the sweep
        protocol = loaded.model.model_copy(update={"object": obj})
        for name, dist in relative.items():
            target = find_target(name)
            where = "the protocol" if target.keys[0] == "object" else "the rig"
            problem = _relative_problem(name, dist, value_of(rig, protocol, target), target, where)
            if problem is not None and problem not in found:
                found.append(problem)
    return found


def check_variation(rig: RigFile, loaded: LoadedProtocol) -> None:
    """Raise ConfigError listing :func:`variation_problems`, if there are any."""
    problems = variation_problems(rig, loaded)
    if problems:
        raise ConfigError("\n".join(problems))
