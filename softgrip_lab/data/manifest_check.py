"""What ``--resume`` relies on in ``manifest.json``, and the check that it was not edited since.

A run records a short checksum of each field a resume reads (the protocol, its ``--set`` values,
the rig, the seed, the trial count...). A resume recomputes them and refuses, naming the field,
when one differs: continuing with another seed or other overrides would mix two runs' data.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from softgrip_lab.core.errors import ConfigError

RESUME_FIELDS = (
    "protocol_path",
    "protocol_sha256",
    "overrides",
    "rig",
    "rig_sha256",
    "seed",
    "n_trials",
    "swept",
    "varied",
)
"""The manifest fields a resume reads."""

_TYPES: dict[str, tuple[type, ...]] = {
    "protocol_path": (str,),
    "protocol_sha256": (str,),
    "overrides": (dict,),
    "rig": (dict,),
    "rig_sha256": (str,),
    "seed": (int,),
    "n_trials": (int,),
    "swept": (list,),
    "varied": (list,),
}

_KIND_WORDS = {str: "a string", int: "an integer", dict: "an object", list: "a list"}


def absolute(path: str) -> str:
    """``path`` made absolute when it names a file (a resume may start in any folder);
    labels such as ``<built-in sim>`` stay as they are."""
    return os.path.abspath(path) if Path(path).is_file() else path


def _digest(value: Any) -> str:
    # The JSON text as the manifest stores it, keys sorted: tuples and lists compare equal.
    text = json.dumps(value, sort_keys=True, ensure_ascii=False, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def manifest_checksums(fields: Mapping[str, Any]) -> dict[str, str]:
    """The checksum of each resume field present in ``fields``."""
    return {name: _digest(fields[name]) for name in RESUME_FIELDS if name in fields}


def _type_problem(name: str, value: Any) -> str | None:
    """Why ``value`` cannot be field ``name``, or None."""
    kinds = _TYPES[name]
    if isinstance(value, bool) or not isinstance(value, kinds):
        return f"field '{name}' = {str(value)[:60]!r} is not {_KIND_WORDS[kinds[0]]}"
    if name in ("seed", "n_trials") and isinstance(value, int) and value < 0:
        return f"field '{name}' = {value} is negative"
    return None


def check_manifest(manifest: Any, where: str, checksums: bool = True) -> dict[str, Any]:
    """The manifest, checked: a mapping whose resume fields have their types (and checksums)."""
    if not isinstance(manifest, dict):
        raise ConfigError(
            f"{where}: manifest.json is corrupt: it holds a "
            f"{type(manifest).__name__}, not an object of fields"
        )
    for name in RESUME_FIELDS:
        if name in manifest and (problem := _type_problem(name, manifest[name])) is not None:
            raise ConfigError(f"{where}: manifest.json is corrupt: {problem}")
    recorded = manifest.get("checksums")
    if recorded is None or not checksums:  # a run from before the checksums: the types only
        return manifest
    if not isinstance(recorded, dict):
        raise ConfigError(f"{where}: manifest.json is corrupt: field 'checksums' is not an object")
    for name in RESUME_FIELDS:
        if name in recorded and recorded[name] != _digest(manifest.get(name)):
            raise ConfigError(
                f"{where}: manifest.json field '{name}' was changed after the run started (it no "
                "longer matches the checksum recorded then); resuming would mix data from "
                "different settings: start a new run"
            )
    return manifest
