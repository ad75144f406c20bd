"""The run manifest (``manifest.json``): one versioned model, read in one place, written through it.

Unknown keys are kept, not refused (``extra="allow"``): a run written by a newer softgrip-lab
with a field this one does not know still reports, and a resume writes that field back as it
found it. ``extra="forbid"`` would make every added field break every older reader, and
``"ignore"`` would silently drop it on the next rewrite. A change that old readers cannot follow
bumps :data:`SCHEMA_VERSION` instead, which they refuse by name.

The fields are strict (a ``true`` is no seed, ``"5"`` no trial count) and lossless: what was
read is written back unchanged, so the checksums a resume compares (of the JSON text of each
field) still match after any number of resumes. Hence :data:`Number`: a float field would turn
``20`` into ``20.0``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal, Self

from pydantic import BaseModel, ConfigDict, Field, JsonValue, ValidationError

from softgrip_lab.control.settings import ControllerGains
from softgrip_lab.core.errors import ConfigError
from softgrip_lab.core.userfile import read_user_text
from softgrip_lab.data.atomic import write_json_atomic
from softgrip_lab.data.manifest_check import check_checksums

SCHEMA_VERSION = 1
"""The manifest layout this code writes and reads. Every manifest so far is version 1 without
saying so: the field is written only once a later layout sets it (the JSON stays as it was)."""

MANIFEST_NAME = "manifest.json"
Number = int | float
"""A number as written: an int stays an int (see the module docstring)."""
RunStatus = Literal["running", "completed", "aborted", "failed"]
"""``running`` until the run ends, then how it ended."""


class _Record(BaseModel):
    """A strict, lossless, immutable part of the manifest that keeps keys it does not know."""

    model_config = ConfigDict(extra="allow", strict=True, frozen=True)


_D_BIAS_PCT = ControllerGains.model_fields["d_bias_pct"].default


class ControllerRecord(_Record):
    """The rig's gains as the run used them (:class:`ControllerGains`, in its order)."""

    K_t: Number | None = Field(None, description="Tracking controller gain (%/deg).")
    z_t: Number | None = Field(None, description="Tracking controller zero.")
    K_f: Number | None = Field(None, description="Force controller gain (%/deg).")
    z_f: Number | None = Field(None, description="Force controller zero.")
    d_bias_pct: Number = Field(_D_BIAS_PCT, description="Dead-zone bias (%); absent: default.")
    contact_duty_min_pct: Number | None = Field(None, description="Duty for contact (%).")
    duty_max_pct: Number | None = Field(None, description="Upper duty limit (%).")


class FingerRecord(_Record):
    """One finger's settings as the run used them."""

    e_tr_deg: Number | None = Field(None, description="Contact threshold on |e_t| (deg).")


class RigRecord(_Record):
    """The rig facts a run records (:func:`softgrip_lab.rig.rigfile.rig_summary`) and its path."""

    name: str | None = Field(None, description="The rig's name.")
    Ts_s: Number = Field(0.1, description="Sampling period (s).")
    clock: str | None = Field(None, description="simulated | realtime.")
    devices: dict[str, str] | None = Field(None, description="Driver name per device role.")
    controller: ControllerRecord = Field(
        default_factory=ControllerRecord, description="The rig's controller settings."
    )
    faults: list[dict[str, JsonValue]] | None = Field(None, description="Injected faults.")
    path: str | None = Field(None, description="The rig file (absolute), or <built-in sim>.")
    fingers: dict[str, FingerRecord] | None = Field(None, description="Per-finger settings.")


class ExecutorRecord(_Record):
    """Where the trials ran (the last start or resume)."""

    kind: str = Field(description="local | dask.")
    workers: int = Field(description="Number of worker processes (1: in the run's process).")


class ResumeRecord(_Record):
    """One ``--resume`` of the run."""

    at_utc: str = Field(description="When the resume started (ISO 8601 UTC, seconds).")
    previous_status: RunStatus | None = Field(description="The status the run had then.")
    trials_left: int = Field(description="Trials the resume had to run.")
    set_aside: list[str] = Field(
        description="Folders of cut-short trials, moved under interrupted/."
    )
    retried: list[int] = Field(description="Trials lost to the infrastructure, redone.")


class RunManifest(_Record):
    """``manifest.json``: what a run was, how it went, and what a resume must find unchanged.

    Every field is optional: a run from an older softgrip-lab lacks the newer ones, and only
    fields that were set (read, or given) are written: the JSON keeps exactly its keys.
    """

    schema_version: int = Field(SCHEMA_VERSION, ge=1, description="Layout version; absent means 1.")
    protocol: str | None = Field(None, description="The protocol's name.")
    protocol_path: str | None = Field(None, description="The protocol file (absolute if a file).")
    protocol_sha256: str | None = Field(None, description="sha256 of the protocol's text.")
    overrides: dict[str, JsonValue] | None = Field(
        None, description="Pinned and changed parameters (--set), replayed by a resume."
    )
    rig: RigRecord = Field(
        default_factory=RigRecord, description="The rig facts and its path (unset: defaults)."
    )
    rig_sha256: str | None = Field(None, description="sha256 of the rig as validated.")
    seed: int = Field(0, ge=0, description="The run's seed (absent: 0; null is refused).")
    version: str | None = Field(None, description="The softgrip-lab version that started it.")
    parameters: dict[str, JsonValue] | None = Field(None, description="Parameter values.")
    swept: list[str] | None = Field(None, description="Swept parameter names, in order.")
    varied: list[str] | None = Field(None, description="Parameters a vary: section draws.")
    n_trials: int | None = Field(None, ge=0, description="Trials in the whole sweep.")
    fingers: dict[str, FingerRecord] | None = Field(None, description="Per-finger settings.")
    warnings: list[str] | None = Field(None, description="The pre-flight checks' warnings.")
    executor: ExecutorRecord | None = Field(None, description="Where the trials ran.")
    checksums: dict[str, str] | None = Field(
        None, description="Short checksum of each field a resume reads (manifest_check)."
    )
    pid: int | None = Field(None, description="Process that writes it (a live run's owner).")
    start_utc: str | None = Field(None, description="Start (ISO 8601 UTC, milliseconds).")
    end_utc: str | None = Field(None, description="End; null while running.")
    status: RunStatus | None = Field(None, description="running | completed | aborted | failed.")
    reason: str | None = Field(None, description="Why it did not complete; null if it did.")
    trials_done: int | None = Field(None, ge=0, description="Trials with a summary row.")
    timing: dict[str, Number] | None = Field(None, description="Worst tick lateness, counts.")
    signal: str | None = Field(None, description="The signal that aborted it (SIGINT...).")
    trials_status: RunStatus | None = Field(
        None, description="How the trials ended, when an interrupt came after them."
    )
    resumed: list[ResumeRecord] | None = Field(None, description="Each --resume, in order.")

    def to_json_dict(self) -> dict[str, Any]:
        """The JSON object ``manifest.json`` holds: the fields that were set, unknown ones kept."""
        return self.model_dump(exclude_unset=True)

    def updated(self, **fields: Any) -> Self:
        """A copy with ``fields`` set (validated; the others as they were)."""
        return self.model_validate({**self.to_json_dict(), **fields})

    @property
    def is_blank(self) -> bool:
        """True when no field is set (an empty ``{}``)."""
        return not self.to_json_dict()


def write_manifest(run_dir: Path, manifest: RunManifest) -> None:
    """Replace ``run_dir/manifest.json`` atomically with ``manifest``."""
    write_json_atomic(Path(run_dir) / MANIFEST_NAME, manifest.to_json_dict())


def read_manifest(
    run_dir: Path | str, where: str | None = None, checksums: bool = False
) -> RunManifest:
    """``run_dir/manifest.json`` checked: a ConfigError naming the file when it is missing, not
    JSON, not an object or has a field of the wrong type; with ``checksums`` (a resume) also
    when a field a resume reads changed since the run started. ``where`` begins the messages
    (default: the run directory)."""
    run = Path(run_dir)
    path = run / MANIFEST_NAME
    if not path.is_file():
        raise ConfigError(f"not a run directory: no {MANIFEST_NAME} in {run}")
    text = read_user_text(path, "run manifest")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(
            f"{path}:{exc.lineno}:{exc.colno}: manifest.json is corrupt: bad JSON: {exc.msg}"
        ) from exc
    return manifest_of(data, where or str(run), checksums)


def manifest_of(data: object, where: str, checksums: bool = False) -> RunManifest:
    """The manifest of parsed JSON ``data`` (see :func:`read_manifest`)."""
    corrupt = f"{where}: manifest.json is corrupt"
    if not isinstance(data, dict):
        raise ConfigError(f"{corrupt}: it holds a {type(data).__name__}, not an object of fields")
    try:
        manifest = RunManifest.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(f"{corrupt}: {_problem(exc, data)}") from None
    if manifest.schema_version > SCHEMA_VERSION:
        raise ConfigError(
            f"{where}: manifest.json has schema_version {manifest.schema_version}; this "
            f"softgrip-lab reads up to {SCHEMA_VERSION}: upgrade softgrip-lab to read this run"
        )
    if checksums:
        check_checksums(data, where)
    return manifest


_KIND_WORDS = {
    "int_type": "an integer",
    "string_type": "a string",
    "float_type": "a number",
    "dict_type": "an object",
    "model_type": "an object",
    "list_type": "a list",
}


def _problem(exc: ValidationError, data: dict[str, Any]) -> str:
    """The first validation error in words: ``field 'seed' = 'five' is not an integer``."""
    error = exc.errors()[0]
    names: list[str] = []
    node: Any = data
    for key in error["loc"]:  # follow the data; what is left names a type (a union member)
        if isinstance(node, dict) and key in node or _indexes(node, key):
            node = node[key]  # type: ignore[index]
            names.append(str(key))
        else:
            break
    shown = f"field '{'.'.join(names)}' = {str(node)[:60]!r}"
    if error["type"] == "greater_than_equal":
        return f"field '{'.'.join(names)}' = {node} is negative"
    union = len(names) < len(error["loc"]) and error["type"] in ("int_type", "float_type")
    kind = "a number" if union else _KIND_WORDS.get(error["type"])
    return f"{shown} is not {kind}" if kind else f"{shown}: {error['msg']}"


def _indexes(node: object, key: object) -> bool:
    """True when ``key`` is an index of the list ``node``."""
    return isinstance(node, list) and isinstance(key, int) and 0 <= key < len(node)
