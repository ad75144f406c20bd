"""The one registry of device drivers, keyed by (role, driver name); open to entry points.

A third-party package adds a driver by declaring, in its ``pyproject.toml``::

    [project.entry-points."softgrip_lab.devices"]
    "valves.my_board" = "my_package.board:make_valves"

where ``make_valves(spec, env)`` returns an object implementing the role's interface in
:mod:`softgrip_lab.core.interfaces`. ``spec`` is the rig file's device entry (a dict with
``driver`` and the driver's own settings); ``env`` gives the clock, the seed and the scene.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from importlib.metadata import entry_points
from typing import Any, Literal

from softgrip_lab.core.errors import SglabError

Role = Literal["bending", "valves", "loadcell", "arm"]
ROLES: tuple[Role, ...] = ("bending", "valves", "loadcell", "arm")
ENTRY_POINT_GROUP = "softgrip_lab.devices"
Factory = Callable[[dict[str, Any], Any], Any]

_DRIVERS: dict[tuple[str, str], Factory] = {}
_loaded = False


def register_driver(role: Role, name: str) -> Callable[[Factory], Factory]:
    """Decorator: register ``factory(spec, env) -> device`` as driver ``name`` for ``role``."""

    def deco(factory: Factory) -> Factory:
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
