"""Run directory reader; tolerates runs cut short (missing summary, half-written last lines)."""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from softgrip_lab.core.columns import NUMERIC_COLUMNS
from softgrip_lab.core.errors import ConfigError
from softgrip_lab.core.userfile import read_user_text
from softgrip_lab.data.manifest import RunManifest, read_manifest
from softgrip_lab.data.writer import trial_dir

# pandas < 3 parses floats up to one ulp off the repr we wrote unless asked to round-trip;
# pandas 3 round-trips by default and deprecates the option.
_FLOAT_OPTIONS: dict[str, Any] = (
    {"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 3 else {}
)


_MEASURED = NUMERIC_COLUMNS - {"step"}  # step is a label to the reader: any text is fine


@dataclass
class RunData:
    """One run directory as loaded: manifest, summary table and access to each trial."""

    dir: Path
    manifest: RunManifest
    summary: pd.DataFrame
    trial_indexes: list[int] = field(default_factory=list)

    def samples(self, index: int) -> pd.DataFrame:
        """Samples of trial ``index``; an incomplete last line (killed run) is dropped."""
        return read_samples(self._trial_dir(index) / "samples.csv")

    def forces(self, index: int) -> pd.DataFrame:
        """Load-cell samples of trial ``index`` at the sensor's rate (forces.csv: t_s, Fx_N,
        Fy_N, Fz_N, F_N); empty for a run written before forces.csv existed."""
        return read_csv_tolerant(self._trial_dir(index) / "forces.csv")

    def events(self, index: int) -> list[dict[str, Any]]:
        """Events of trial ``index``; an incomplete last line (killed run) is skipped."""
        return read_jsonl_tolerant(self._trial_dir(index) / "events.jsonl")

    @property
    def protocol_text(self) -> str | None:
        """The resolved protocol text, or None if ``protocol.yaml`` was never written."""
        path = self.dir / "protocol.yaml"
        return read_user_text(path, "resolved protocol") if path.exists() else None

    def _trial_dir(self, index: int) -> Path:
        """Folder of trial ``index``; ConfigError if the run has no such trial."""
        if index not in self.trial_indexes:
            raise ConfigError(f"run {self.dir} has no trial {index} (has {self.trial_indexes})")
        return trial_dir(self.dir, index)


def load_run(run_dir: Path | str) -> RunData:
    """Load a run directory written by :class:`~softgrip_lab.data.writer.RunWriter`."""
    run = Path(run_dir)
    # The reports need its fields' types, not the checksums that guard a resume
    manifest = read_manifest(run)
    return RunData(
        dir=run,
        manifest=manifest,
        summary=read_csv_tolerant(run / "summary.csv"),
        trial_indexes=_trial_indexes(run),
    )


def _trial_indexes(run: Path) -> list[int]:
    """Sorted indexes of the ``trials/<digits>/`` folders."""
    trials = run / "trials"
    if not trials.is_dir():
        return []
    return sorted(int(p.name) for p in trials.iterdir() if p.is_dir() and p.name.isdigit())


def read_csv_tolerant(path: Path) -> pd.DataFrame:
    """Read a CSV written by the run writer; missing or empty file gives an empty DataFrame."""
    if not path.is_file():
        return pd.DataFrame()
    data = path.read_bytes()
    # A kill -9 mid-write leaves a line without its newline: keep only complete lines.
    end = data.rfind(b"\n") + 1
    if end == 0:
        return pd.DataFrame()
    try:
        return pd.read_csv(
            io.BytesIO(data[:end]),
            encoding="utf-8",
            **_FLOAT_OPTIONS,
            # Only what the writer emits for None/NaN; a step named "NA" or "None" stays text.
            keep_default_na=False,
            na_values=["", "nan"],
        )
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: corrupt CSV: {str(exc).strip()[:200]}") from exc


def read_samples(path: Path) -> pd.DataFrame:
    """A samples.csv, tolerant of a cut-short last line; a non-number in a measured column is a
    located ConfigError (corrupt, not cut short)."""
    return _numeric(read_csv_tolerant(path), path)


def _numeric(samples: pd.DataFrame, path: Path) -> pd.DataFrame:
    """``samples`` after checking that every numeric column holds numbers (else where not)."""
    for column in _MEASURED.intersection(samples.columns):
        values = samples[column]
        if pd.api.types.is_numeric_dtype(values) or pd.api.types.is_bool_dtype(values):
            continue
        bad = (pd.to_numeric(values, errors="coerce").isna() & values.notna()).to_numpy()
        if not bad.any():  # no rows, or all empty
            continue
        row = int(bad.argmax())
        raise ConfigError(
            f"{path}:{row + 2}: samples.csv is corrupt: {column} = "
            f"{str(values.iloc[row])[:40]!r} is not a number"
        )
    return samples


def read_jsonl_tolerant(path: Path) -> list[dict[str, Any]]:
    """Read a JSONL file; a truncated last line is skipped, a bad line elsewhere is an error."""
    if not path.is_file():
        return []
    lines = path.read_text(encoding="utf-8", errors="replace").split("\n")
    records: list[dict[str, Any]] = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as exc:
            if number == len(lines):  # last piece, no newline after it: cut short by a kill
                break
            raise ConfigError(f"{path}:{number}:{exc.colno}: bad JSON line: {exc.msg}") from exc
        if not isinstance(record, dict):
            raise ConfigError(
                f"{path}:{number}:1: events.jsonl is corrupt: the line holds a "
                f"{type(record).__name__}, not an event object"
            )
        records.append(record)
    return records
