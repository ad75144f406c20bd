"""Protocol limits against the rig's: a protocol may tighten them, never loosen them, and may
not ask for more than they allow (a pull faster or longer, a ramp higher, a pull along Z on the
planar twin)."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from typing import Any

from softgrip_lab.engine.limits import effective_limits
from softgrip_lab.engine.rigfile import RigFile, RigLimits
from softgrip_lab.errors import Problem
from softgrip_lab.protocol.limits import ProtocolLimits
from softgrip_lab.protocol.loader import MAX_POINTS_CHECKED, LoadedProtocol
from softgrip_lab.protocol.models import ProtocolBase

#: each limit's unit, as its field declares it
UNITS = {name: f.json_schema_extra["unit"]  # type: ignore[index]
         for name, f in ProtocolLimits.model_fields.items()}
#: step field -> the limit it must stay within
STEP_FIELDS = {"speed_mm_s": "max_arm_speed_mm_s", "distance_mm": "max_arm_travel_mm",
               "to_deg": "max_bending_deg", "from_deg": "max_bending_deg"}


def _loosened(loaded: LoadedProtocol, rig: RigFile, rig_path: str) -> Iterator[Problem]:
    for key, value in loaded.model.limits.model_dump(exclude_none=True).items():
        allowed = getattr(rig.limits, key)
        if value > allowed:
            line, col = loaded.doc.locate(("limits", key))
            yield Problem(loaded.path, line, col,
                          f"limits.{key} = {value:g} {UNITS[key]} loosens the rig's limit of "
                          f"{allowed:g} {UNITS[key]} ({rig_path}); a protocol may only tighten it")


def _asks_too_much(loaded: LoadedProtocol, protocol: ProtocolBase, limits: RigLimits,
                   where: str) -> Iterator[Problem]:
    """Steps of one resolved protocol beyond the effective limits (the duty ceiling is clamped
    to the duty limit instead: see :func:`~softgrip_lab.engine.trial.gains_for`)."""
    for i, step in enumerate(protocol.steps):  # type: ignore[attr-defined]
        for name, key in STEP_FIELDS.items():
            value: Any = getattr(step, name, None)
            if isinstance(value, (int, float)) and value > getattr(limits, key):
                line, col = loaded.doc.locate(("steps", i, name))
                yield Problem(loaded.path, line, col,
                              f"steps[{i}] ({step.kind}): {name} = {value:g} exceeds the limit of "
                              f"{getattr(limits, key):g} {UNITS[key]} (limits.{key}){where}")


def _twin_arm(rig: RigFile) -> bool:
    """True when the arm moves the twin's object: the sim arm, or the stub on a rig with a
    simulated device (see :func:`~softgrip_lab.devices.builtin.stub_arm`)."""
    arm = rig.devices.arm.driver
    return arm == "sim" or (arm == "stub" and any(
        spec.driver.startswith("sim") for role, spec in rig.devices if role != "arm"))


def _planar_pulls(loaded: LoadedProtocol, protocol: ProtocolBase, rig: RigFile, rig_path: str,
                  where: str) -> Iterator[Problem]:
    """Pulls along Z on a rig whose arm is the twin's: its world is the plate's plane, so the
    object would stay gripped while the move "completes"."""
    if not _twin_arm(rig):
        return
    for i, step in enumerate(protocol.steps):  # type: ignore[attr-defined]
        axis = getattr(step, "axis", None) if step.kind == "pull" else None
        if axis in ("+Z", "-Z"):
            line, col = loaded.doc.locate(("steps", i, "axis"))
            yield Problem(loaded.path, line, col,
                          f"steps[{i}] (pull): axis = {axis} cannot be pulled on rig '{rig.name}' "
                          f"({rig_path}): its arm is the twin's (devices.arm: "
                          f"{rig.devices.arm.driver}), which moves in the plate's plane only "
                          f"(+X, -X, +Y, -Y); a real arm pulls along Z{where}")


def limit_problems(loaded: LoadedProtocol, rig: RigFile, rig_path: str) -> list[Problem]:
    """Every limit a protocol loosens or goes beyond, at every grid point (up to a bound)."""
    found: dict[str, Problem] = {str(p): p for p in _loosened(loaded, rig, rig_path)}
    for values in itertools.islice(loaded.points(), MAX_POINTS_CHECKED):
        protocol = loaded.resolve(values)
        limits = effective_limits(rig.limits, protocol)
        shown = ", ".join(f"{k} = {v}" for k, v in values.items())
        at = f" (at {shown})" if shown else ""
        for p in _asks_too_much(loaded, protocol, limits, at):
            found.setdefault(p.message.split(" (at ")[0], p)
        for p in _planar_pulls(loaded, protocol, rig, rig_path, at):
            found.setdefault(p.message.split(" (at ")[0], p)
    return list(found.values())
