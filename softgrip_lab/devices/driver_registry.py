"""The one registry of device drivers, keyed by (role, driver name); open to entry points.

A third-party package adds a driver by declaring, in its ``pyproject.toml``::

    [project.entry-points."softgrip_lab.devices"]
    "valves.my_board" = "my_package.board:make_valves"

where ``make_valves(spec, env)`` returns an object implementing the role's interface in
:mod:`softgrip_lab.core.interfaces`. ``spec`` is the rig file's device entry (a dict with
``driver`` and the driver's own settings); ``env`` (a :class:`DriverEnv`) gives the trial's
clock and seed; the twin's drivers also get the rig, the scene and the simulated world
(:class:`softgrip_lab.sim.drivers.SimEnv`).
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, Literal, Protocol, TypeVar

from softgrip_lab.core.errors import SglabError
from softgrip_lab.core.interfaces import Clock

Role = Literal["bending", "valves", "loadcell", "arm"]
ROLES: tuple[Role, ...] = ("bending", "valves", "loadcell", "arm")
ENTRY_POINT_GROUP = "softgrip_lab.devices"


class DriverEnv(Protocol):
    """What the rig assembly hands every driver factory (``rig.assembly.RigEnv`` is one)."""

    @property
    def clock(self) -> Clock:
        """The trial's clock (trial time, restarting at 0 when the trial starts)."""
        ...

    @property
    def seed(self) -> int:
        """The trial's seed: a driver's own noise streams derive from it."""
        ...

    @property
    def record_dir(self) -> Path | None:
        """Where a rendering device records its frames (``--record-video``), else None."""
        ...


Factory = Callable[[dict[str, Any], DriverEnv], object]
"""``factory(spec, env) -> device``: a driver of one role."""
# A factory that asks for more of the env than DriverEnv (the twin's SimEnv, a layer above)
# is registered too: the env param is left open here, the assembly's RigEnv satisfies both.
_F = TypeVar("_F", bound=Callable[[dict[str, Any], Any], object])

_DRIVERS: dict[tuple[str, str], Factory] = {}
_loaded = False


def register_driver(role: Role, name: str) -> Callable[[_F], _F]:
    """Decorator: register ``factory(spec, env) -> device`` as driver ``name`` for ``role``."""

    def deco(factory: _F) -> _F:
        _DRIVERS[(role, name)] = factory
        return factory

    return deco


def _load_plugins() -> None:
    """Import the built-in drivers and every ``softgrip_lab.devices`` entry point, once."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    from softgrip_lab.devices.builtin import SIM_DRIVER_MODULES  # registers the hardware drivers

    for module in SIM_DRIVER_MODULES:
        import_module(module)

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        role, _, name = ep.name.partition(".")
        if role not in ROLES or not name:
            raise SglabError(
                f"device plug-in '{ep.name}': name it ROLE.DRIVER, ROLE one of {ROLES}"
            )
        try:
            _DRIVERS[(role, name)] = ep.load()
        except Exception as exc:  # say which plug-in broke instead of a bare traceback
            raise SglabError(
                f"device plug-in '{ep.name}' ({ep.value}) failed to load: {exc}"
            ) from exc


def drivers() -> dict[tuple[str, str], Factory]:
    """Every registered driver factory by (role, name)."""
    _load_plugins()
    return dict(_DRIVERS)


def driver_names(role: str) -> list[str]:
    """The driver names registered for a role."""
    return sorted(name for (r, name) in drivers() if r == role)
