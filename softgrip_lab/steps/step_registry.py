"""The one registry of step kinds: built-ins register themselves, plug-ins via entry points.

A third-party package adds a step kind by declaring, in its ``pyproject.toml``::

    [project.entry-points."softgrip_lab.steps"]
    my_kind = "my_package.steps:MyStep"

where ``MyStep`` subclasses :class:`softgrip_lab.steps.base.Step` with ``kind: Literal["my_kind"]``.
"""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points
from typing import TypeVar

from softgrip_lab.core.errors import SglabError

ENTRY_POINT_GROUP = "softgrip_lab.steps"
BUILTIN_MODULES = (
    "softgrip_lab.steps.fingers",
    "softgrip_lab.steps.timing",
    "softgrip_lab.steps.excitation",
)

S = TypeVar("S", bound=type)
_KINDS: dict[str, type] = {}
_loaded = False


def kind_of(cls: type) -> str:
    """The ``kind`` literal a step class declares."""
    field = cls.model_fields.get("kind")  # type: ignore[attr-defined]
    if field is None or not isinstance(field.default, str):
        raise SglabError(f"step class {cls.__name__} must declare kind: Literal['...'] = '...'")
    return field.default


def register_step(cls: S) -> S:
    """Class decorator: add a step kind to the registry (a kind can be registered only once)."""
    kind = kind_of(cls)
    if kind in _KINDS and _KINDS[kind] is not cls:
        raise SglabError(
            f"step kind '{kind}' is registered twice ({_KINDS[kind].__name__}, {cls.__name__})"
        )
    _KINDS[kind] = cls
    return cls


def _load_plugins() -> None:
    """Import the built-in step modules and every ``softgrip_lab.steps`` entry point, once."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    for module in BUILTIN_MODULES:
        importlib.import_module(module)
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            cls = ep.load()
        except Exception as exc:  # a broken plug-in must say which one, not crash the CLI
            raise SglabError(
                f"step plug-in '{ep.name}' ({ep.value}) failed to load: {exc}"
            ) from exc
        register_step(cls)


def step_kinds() -> dict[str, type]:
    """Every registered step kind, built-in and plug-in, by name."""
    _load_plugins()
    return dict(_KINDS)
