"""Optional dependencies (the ``[lab]``, ``[dask]``... extras), imported when first needed."""

from __future__ import annotations

import importlib
from types import ModuleType

from softgrip_lab.core.errors import ConfigError


def optional_module(name: str, hint: str) -> ModuleType:
    """Import module ``name``; a ConfigError saying ``hint`` (what needs it, how to install it)
    when it is not installed."""
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise ConfigError(hint) from exc
