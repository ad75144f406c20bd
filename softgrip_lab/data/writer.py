"""Run folder writer: manifest, protocol, per-trial streamed samples, forces and events, summary."""

from __future__ import annotations

import itertools
import json
import numbers
import os
import re
import time
from collections.abc import Callable, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from types import TracebackType
from typing import Any, Literal, Self

import numpy as np

from softgrip_lab.core.columns import FORCE_COLUMNS
from softgrip_lab.core.errors import ConfigError, DiskFull
from softgrip_lab.data.atomic import write_json_atomic, write_text_atomic
from softgrip_lab.data.forces_csv import ForceFile
from softgrip_lab.data.manifest import RunManifest
from softgrip_lab.data.runlock import RunLock, disk_full

#: Samples and forces reach the OS at least this often (wall time): ``kill -9`` loses at most
#: this much of them.
FLUSH_INTERVAL_S = 0.5
_BUFFER_BYTES = 1 << 16
_SAFE_NAME = re.compile(r"[A-Za-z0-9._-]+")
_NEEDS_QUOTES = re.compile(r'[",\r\n]').search
_RESERVED = ("start_utc", "end_utc", "status", "reason", "pid")
FinalStatus = Literal["completed", "aborted", "failed"]
"""The manifest ``status`` values :meth:`RunWriter.finish` accepts (``running`` until then)."""
_FINAL_STATUSES = ("completed", "aborted", "failed")


def trial_dir(run_dir: Path | str, index: int) -> Path:
    """``<run dir>/trials/NNN``: where trial ``index`` writes (zero-padded, from 000)."""
    return Path(run_dir) / "trials" / f"{index:03d}"


def make_run_dir(
    out: Path | None,
    protocol_name: str,
    root: Path = Path("reports"),
    now: datetime | None = None,
) -> Path:
    """Create and return the run folder: ``out`` if given, else ``root/<name>/<UTC stamp>/``."""
    claim = claim_run_dir(out, protocol_name, root, now)
    claim.release()  # the lock file stays: the folder is claimed for good
    return claim.dir


def claim_run_dir(
    out: Path | None,
    protocol_name: str,
    root: Path = Path("reports"),
    now: datetime | None = None,
) -> RunLock:
    """Create the run folder (as :func:`make_run_dir`) and hold its lock: its first file."""
    if out is not None:
        return _prepare_out_dir(Path(out))
    _check_protocol_name(protocol_name)
    stamp = _as_utc(now or datetime.now(UTC)).strftime("%Y%m%dT%H%M%SZ")
    base = Path(root) / protocol_name
    try:
        base.mkdir(parents=True, exist_ok=True)
        return RunLock.create(_claim_new_dir(base, stamp))
    except OSError as exc:
        raise ConfigError(f"cannot create run folder under {base}: {exc.strerror}") from exc


def _claim_new_dir(base: Path, stamp: str) -> Path:
    """Create ``base/stamp``, else ``stamp-2``, ``stamp-3``...: the first name still free."""
    for n in itertools.count(1):
        candidate = base / (stamp if n == 1 else f"{stamp}-{n}")
        try:
            # No exist_ok: mkdir claims the name atomically, even against a concurrent run.
            candidate.mkdir()
            return candidate
        except FileExistsError:
            continue
    raise AssertionError("unreachable")  # pragma: no cover


def _is_empty(folder: Path) -> bool:
    """True when ``folder`` holds nothing."""
    return not any(folder.iterdir())


def _prepare_out_dir(out: Path) -> RunLock:
    """Create an explicit ``--out`` folder and claim it, refusing one that holds anything."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output path {out} exists and is not a folder; choose another --out")
    try:
        out.mkdir(parents=True, exist_ok=True)
        if not _is_empty(out):
            raise ConfigError(f"output folder {out} is not empty; choose another --out")
        # The emptiness check alone races another run; creating the lock file exclusively
        # does not: of two runs, one creates it and the other is refused here.
        return RunLock.create(out)
    except FileExistsError:
        raise ConfigError(f"output folder {out} is not empty; choose another --out") from None
    except OSError as exc:
        raise ConfigError(f"cannot create output folder {out}: {exc.strerror}") from exc


def _check_protocol_name(name: str) -> None:
    """Reject names that could escape the reports root or are awkward as folder names."""
    if not isinstance(name, str) or name == "":
        raise ConfigError("protocol name is empty; it names the run folder under the reports root")
    if name in (".", "..") or not _SAFE_NAME.fullmatch(name):
        raise ConfigError(
            f"protocol name {name!r} is not usable as a folder name: use only letters, digits, "
            "'.', '_' and '-' (not '.' or '..'), or pass --out"
        )


def _as_utc(moment: datetime) -> datetime:
    """Convert to UTC; a naive datetime is taken to be UTC already."""
    if moment.tzinfo is None:
        return moment.replace(tzinfo=UTC)
    return moment.astimezone(UTC)


def _utc_text(moment: datetime) -> str:
    """ISO 8601 UTC text with milliseconds, e.g. ``2024-05-01T12:00:00.123Z``."""
    return _as_utc(moment).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def _format_str(text: str) -> str:
    """CSV field for a string, quoted (RFC 4180) only when it holds a comma, quote or newline."""
    if _NEEDS_QUOTES(text):
        return '"' + text.replace('"', '""') + '"'
    return text


def _format_bool(flag: bool) -> str:
    """Bools as 0/1, so readers get an integer column."""
    return "1" if flag else "0"


def _format_other(value: Any) -> str:
    """Slow path for types not in the dispatch table (numpy scalars, subclasses, objects)."""
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return _format_bool(bool(value))
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        # float.__repr__, not repr(): numpy 2 scalars repr as "np.float64(...)".
        return float.__repr__(float(value))
    return _format_str(str(value))


# Exact-type dispatch keeps the hot path to one dict lookup; float repr is shortest round-trip.
_FORMATTERS: dict[type, Callable[[Any], str]] = {
    float: float.__repr__,
    int: int.__repr__,
    str: _format_str,
    bool: _format_bool,
    type(None): lambda _: "",
}


def format_field(value: Any) -> str:
    """Format one CSV field exactly as ``samples.csv`` and ``summary.csv`` store it."""
    return _FORMATTERS.get(type(value), _format_other)(value)


def _csv_line(values: Sequence[Any]) -> str:
    """One CSV line with its terminating newline."""
    get = _FORMATTERS.get
    return ",".join([get(type(v), _format_other)(v) for v in values]) + "\n"


def _check_columns(columns: Sequence[str]) -> tuple[str, ...]:
    """Column names must be non-empty, unique strings."""
    cols = tuple(columns)
    if not cols or not all(isinstance(c, str) and c for c in cols):
        raise ValueError(f"columns must be non-empty strings, got {cols!r}")
    if len(set(cols)) != len(cols):
        raise ValueError(f"duplicate column names in {cols!r}")
    return cols


def summary_line(row: Mapping[str, Any], columns: Sequence[str], where: str = "summary row") -> str:
    """One summary.csv line: ``row``'s values in ``columns`` order, missing ones empty."""
    unknown = [k for k in row if k not in columns]
    if unknown:
        raise ValueError(f"{where} has keys not in columns: {unknown}")
    return _csv_line([row.get(c) for c in columns])


def summary_text(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> str:
    """The whole of summary.csv: the header, then a line per row."""
    cols = _check_columns(columns)
    lines = [",".join([_format_str(c) for c in cols]) + "\n"]
    lines += [summary_line(row, cols, f"summary row {i}") for i, row in enumerate(rows)]
    return "".join(lines)


def _json_default(value: Any) -> Any:
    """JSON fallback: numpy scalars and arrays as their Python values, anything else as str."""
    if isinstance(value, (np.generic, np.ndarray)):
        return value.tolist()
    return str(value)


class TrialWriter:
    """Streams a trial's ``samples.csv``, ``forces.csv`` and ``events.jsonl``; a context manager."""

    def __init__(self, trial_dir: Path, columns: Sequence[str], keep_forces: bool = False) -> None:
        self.dir = Path(trial_dir)
        self.columns = _check_columns(columns)
        self._ncols = len(self.columns)
        self.dir.mkdir(parents=True, exist_ok=True)
        # Mode "x": a trial's data is never silently overwritten.
        self._samples = open(  # noqa: SIM115 - closed in close()
            self.dir / "samples.csv", "x", encoding="utf-8", newline="", buffering=_BUFFER_BYTES
        )
        try:
            self._events = open(  # noqa: SIM115 - closed in close()
                self.dir / "events.jsonl", "x", encoding="utf-8", newline=""
            )
            try:
                self._forces = ForceFile(
                    self.dir / "forces.csv", 4 * _BUFFER_BYTES, keep=keep_forces
                )
            except BaseException:
                self._events.close()
                raise
        except BaseException:
            self._samples.close()
            raise
        self.append_forces = self._forces.append
        """Queue load-cell samples, an array ``(n, 4)`` of t_s, Fx, Fy, Fz (the hot path)."""
        self._write = self._samples.write
        self._closed = False
        self._full: DiskFull | None = None
        try:
            self._write(",".join([_format_str(c) for c in self.columns]) + "\n")
            self._flush_samples()
        except OSError as exc:
            error = self._failed(exc, "samples.csv")
            self.close()
            raise error from exc

    def append(self, row: Sequence[Any]) -> None:
        """Append one sample row (values in column order); the hot path."""
        if len(row) != self._ncols:
            raise ValueError(f"row has {len(row)} values, expected {self._ncols} columns")
        get = _FORMATTERS.get
        try:
            if self._full is not None:
                raise self._full
            self._write(",".join([get(type(v), _format_other)(v) for v in row]) + "\n")
            # Checked every row, not every N: at a 10 Hz real rig N rows could be many seconds.
            if time.monotonic() >= self._flush_due:
                self._flush_samples()
        except OSError as exc:
            raise self._failed(exc, "samples.csv") from exc

    def _failed(self, exc: OSError, name: str) -> OSError | DiskFull:
        """A write error in words; once the disk is full, nothing more is written to this trial
        (a trial_end written then would claim an ending that did not happen)."""
        error = disk_full(exc, self.dir / name, self.dir.parent.parent)
        if isinstance(error, DiskFull):
            self._full = error
        return error

    def forces(self) -> Any:
        """forces.csv as reading it back gives it (a DataFrame), from memory (``keep_forces``)."""
        import pandas as pd  # only the measures need it, after the trial

        # kept() is a fresh array: the frame may own it (pandas 3 would copy it again)
        return pd.DataFrame(self._forces.kept(), columns=list(FORCE_COLUMNS), copy=False)

    def event(self, kind: str, t_s: float, /, **data: Any) -> None:
        """Append one event line ``{"t_s", "event", **data}`` to ``events.jsonl`` and flush it."""
        # Positional-only, so data may use the names "kind" (e.g. a step's kind) and "t_s"...
        clash = [k for k in ("t_s", "event") if k in data]
        if clash:  # ... but these two would overwrite the record's own fields.
            raise ValueError(f"event data may not use the keys {clash}")
        record = {"t_s": t_s, "event": kind, **data}
        if self._full is not None:
            raise self._full
        try:
            self._events.write(json.dumps(record, ensure_ascii=False, default=_json_default) + "\n")
            self._events.flush()
        except OSError as exc:
            raise self._failed(exc, "events.jsonl") from exc

    def flush(self) -> None:
        """Hand buffered samples, forces and events to the OS now."""
        try:
            self._flush_samples()
            self._events.flush()
        except OSError as exc:
            raise self._failed(exc, "samples.csv") from exc

    def close(self) -> None:
        """Flush and close the three files; safe to call more than once."""
        if self._closed:
            return
        self._closed = True
        try:
            self._close_one(self._samples.close, "samples.csv")
        finally:
            try:
                self._close_one(self._forces.close, "forces.csv")
            finally:
                self._events.close()

    def _close_one(self, close: Callable[[], None], name: str) -> None:
        """Close one file; a failed last write is said once (DiskFull when the disk is full)."""
        try:
            close()
        except OSError as exc:
            if self._full is None:  # already said: the trial stopped at the first full write
                raise self._failed(exc, name) from exc

    @property
    def closed(self) -> bool:
        """True once :meth:`close` ran."""
        return self._closed

    def _flush_samples(self) -> None:
        """Flush samples and forces, and schedule the next time-based flush."""
        self._samples.flush()
        self._forces.flush()
        self._flush_due = time.monotonic() + FLUSH_INTERVAL_S

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


class RunWriter:
    """Writes one run directory: manifest.json, protocol.yaml, trials/<NNN>/, summary.csv."""

    def __init__(
        self,
        run_dir: Path,
        utcnow: Callable[[], datetime] | None = None,
        lock: RunLock | None = None,
    ) -> None:
        self.dir = Path(run_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self._utcnow = utcnow
        self._manifest: RunManifest | None = None
        # A run's writer holds the folder's lock until finish(); a bare writer (tests, reports)
        # takes none.
        self._lock = lock
        if lock is not None:
            lock.reserve()

    @property
    def manifest(self) -> RunManifest:
        """The manifest as last written (immutable)."""
        return self._require_manifest()

    @classmethod
    def reopen(cls, run_dir: Path, manifest: RunManifest, lock: RunLock | None = None) -> RunWriter:
        """A writer for an unfinished run (``--resume``) from its checked manifest: ``running``."""
        writer = cls(run_dir, lock=lock)
        writer._manifest = manifest.updated(
            end_utc=None, status="running", reason=None, pid=os.getpid()
        )
        writer._save_manifest()
        return writer

    def write_protocol(self, text: str) -> None:
        """Write the resolved protocol text to ``protocol.yaml`` atomically."""
        self._atomic(write_text_atomic, "protocol.yaml", text)

    def start_manifest(self, manifest: RunManifest | None = None) -> None:
        """Write ``manifest.json``: ``manifest``'s fields, then the pid, start/end UTC,
        ``status: running`` and the reason."""
        head = manifest if manifest is not None else RunManifest()
        _reject_reserved(head.to_json_dict(), "start_manifest")
        self._manifest = head.updated(
            pid=os.getpid(),  # so --resume can tell a live run from a dead one
            start_utc=self._now(),
            end_utc=None,
            status="running",
            reason=None,
        )
        self._save_manifest()

    def update_manifest(self, **fields: Any) -> None:
        """Add or replace manifest fields (validated by :class:`RunManifest`) and rewrite it."""
        _reject_reserved(fields, "update_manifest")
        self._manifest = self._require_manifest().updated(**fields)
        self._save_manifest()

    def finish(self, status: FinalStatus, reason: str | None = None, **fields: Any) -> None:
        """Record the final ``status``, ``reason``, ``end_utc`` and any extra fields."""
        if status not in _FINAL_STATUSES:
            raise ValueError(f"status must be one of {_FINAL_STATUSES}, got {status!r}")
        _reject_reserved(fields, "finish")
        self._manifest = self._require_manifest().updated(
            **fields, end_utc=self._now(), status=status, reason=reason
        )
        try:
            self._save_manifest()
        finally:
            self.close()

    def close(self) -> None:
        """Release the run directory's lock (and space reserve), if this writer holds it."""
        if self._lock is not None:
            self._lock.release()

    def trial(self, index: int, columns: Sequence[str]) -> TrialWriter:
        """Open ``trials/<NNN>/`` (zero-padded, from 000) for streaming."""
        if isinstance(index, bool) or not isinstance(index, int) or index < 0:
            raise ValueError(f"trial index must be an int >= 0, got {index!r}")
        return TrialWriter(trial_dir(self.dir, index), columns)

    def write_summary(self, rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> None:
        """Rewrite ``summary.csv`` atomically: ``columns`` in order, missing values empty."""
        self._atomic(write_text_atomic, "summary.csv", summary_text(rows, columns))

    def _now(self) -> str:
        """UTC timestamp text from the injected clock, or the system clock."""
        return _utc_text(self._utcnow() if self._utcnow else datetime.now(UTC))

    def _require_manifest(self) -> RunManifest:
        """The manifest; fails if :meth:`start_manifest` has not run."""
        if self._manifest is None:
            raise RuntimeError("start_manifest() must be called first")
        return self._manifest

    def _save_manifest(self) -> None:
        """Atomically rewrite manifest.json."""
        self._atomic(write_json_atomic, "manifest.json", self._require_manifest().to_json_dict())

    def _atomic(self, write: Callable[[Path, Any], None], name: str, content: Any) -> None:
        """Replace file ``name`` atomically; a full disk is a :class:`DiskFull`."""
        try:
            write(self.dir / name, content)
        except OSError as exc:
            raise disk_full(exc, self.dir / name, self.dir) from exc


def _reject_reserved(fields: Mapping[str, Any], method: str) -> None:
    """Status and times are set only by start_manifest/finish, keeping the lifecycle honest."""
    bad = [k for k in _RESERVED if k in fields]
    if bad:
        raise ValueError(f"{method}() may not set {bad}; use start_manifest()/finish()")
