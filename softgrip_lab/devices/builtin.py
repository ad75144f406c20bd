"""The built-in drivers: the simulated rig's devices and the stub arm."""

from __future__ import annotations

from typing import Any

from softgrip_lab.devices.registry import register_driver
from softgrip_lab.sim.devices import SimArm, SimBending, SimLoadCell, SimValves, StubArm


@register_driver("bending", "sim")
def sim_bending(spec: dict[str, Any], env: Any) -> SimBending:
    """Bending from the simulated fingers (with the twin's camera noise)."""
    return SimBending(env.world())


@register_driver("valves", "sim")
def sim_valves(spec: dict[str, Any], env: Any) -> SimValves:
    """Valves that drive the simulated fingers' plant."""
    return SimValves(env.world())


@register_driver("loadcell", "sim")
def sim_loadcell(spec: dict[str, Any], env: Any) -> SimLoadCell:
    """The net force of the simulated fingers on the object, with sensor noise."""
    return SimLoadCell(env.world())


@register_driver("arm", "sim")
def sim_arm(spec: dict[str, Any], env: Any) -> SimArm:
    """An arm that moves the simulated object."""
    return SimArm(env.world())


@register_driver("arm", "stub")
def stub_arm(spec: dict[str, Any], env: Any) -> SimArm | StubArm:
    """No real arm: on a simulated rig it drags the simulated object, else it integrates time."""
    if env.has_world:
        return SimArm(env.world())
    return StubArm(env.clock)


# Hardware drivers register themselves on import; their libraries are imported lazily.
# OpenCV comes with the [lab] extra: the camera drivers import it when built, and say how to get it
from softgrip_lab.devices import camera as _camera  # noqa: F401
from softgrip_lab.devices import franka as _franka  # noqa: F401
from softgrip_lab.devices import loadcell as _loadcell  # noqa: F401
from softgrip_lab.devices import valveboard as _valveboard  # noqa: F401
