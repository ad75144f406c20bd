"""Run data: the streaming run directory writer, its reader, the manifest, atomic file writes."""

from typing import TYPE_CHECKING, Any

from softgrip_lab.data.atomic import write_json_atomic, write_text_atomic
from softgrip_lab.data.manifest import RunManifest, read_manifest
from softgrip_lab.data.writer import (
    FLUSH_INTERVAL_S,
    RunWriter,
    TrialWriter,
    format_field,
    make_run_dir,
)

__all__ = [
    "FLUSH_INTERVAL_S",
    "RunData",
    "RunManifest",
    "RunWriter",
    "TrialWriter",
    "format_field",
    "load_run",
    "make_run_dir",
    "read_manifest",
    "write_json_atomic",
    "write_text_atomic",
]

if TYPE_CHECKING:
    from softgrip_lab.data.reader import RunData, load_run


def __getattr__(name: str) -> Any:
    """The reader (pandas) only when it is used: ``sglab validate`` never needs it."""
    if name in ("RunData", "load_run"):
        from softgrip_lab.data import reader

        return getattr(reader, name)
    raise AttributeError(f"module 'softgrip_lab.data' has no attribute {name!r}")
