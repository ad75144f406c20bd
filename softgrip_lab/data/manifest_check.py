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


def check_checksums(data: Mapping[str, Any], where: str) -> None:
    """Refuse, naming the field, a resume field of ``data`` (the manifest's JSON object, its
    types already checked) that no longer matches its recorded checksum; a run from before the
    checksums has none to compare."""
    recorded = data.get("checksums")
    if not isinstance(recorded, dict):
        return
    for name in RESUME_FIELDS:
        if name in recorded and recorded[name] != _digest(data.get(name)):
            raise ConfigError(
                f"{where}: manifest.json field '{name}' was changed after the run started (it no "
                "longer matches the checksum recorded then); resuming would mix data from "
                "different settings: start a new run"
            )
