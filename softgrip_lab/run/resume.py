"""``sglab run --resume RUN_DIR``: continue an unfinished sweep where it stopped.

A trial counts as done when its row reached ``summary.csv``. Every other trial runs again from
its start, with the seed it had (a pull-out destroys the grasp, so a trial cut short cannot be
continued). What a cut-short trial had written is kept, moved to ``interrupted/NNN-<k>/``. The
protocol and the rig must be the ones the run started with: their hashes are compared. What else
a resume relies on is checked too, so that two runs' data never mix: the manifest's fields
against the checksums recorded at the start, each summary row against the trial it claims to
be. The run directory's lock is taken before the checks and held to the end: one writer at a time.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.data.manifest import ExecutorRecord, ResumeRecord, RunManifest, read_manifest
from softgrip_lab.data.runlock import LOCK_NAME, RunLock
from softgrip_lab.data.summary import read_recorded
from softgrip_lab.data.writer import RunWriter, format_field, trial_dir
from softgrip_lab.protocol.loader import LoadedProtocol, TrialPoint, load_protocol
from softgrip_lab.rig.rigfile import RigFile, load_rig
from softgrip_lab.run.execute import INFRA_PREFIX, is_infrastructure
from softgrip_lab.run.runner import (
    Run,
    RunExecutor,
    RunOptions,
    columns_of,
    make_executor,
    rig_sha256,
    start_and_drive,
)
from softgrip_lab.trial.operator import require_operator


@dataclass
class ResumePlan:
    """What a resumed run starts from: protocol, rig, the rows already done, the trials to run.

    ``lock`` is the run directory's lock, held from the plan on so that nothing changes between
    the checks and the resume; :func:`resume_run` hands it to the writer.
    """

    run_dir: Path
    manifest: RunManifest
    loaded: LoadedProtocol
    rig: RigFile
    done_rows: list[dict[str, Any]]
    todo: list[TrialPoint]
    lost: list[dict[str, Any]] = field(default_factory=list)
    """Rows of trials the infrastructure lost (a dead worker, a full disk)."""
    retry_failed: bool = False
    lock: RunLock | None = None
    """The run's lock, held from the plan on (one writer at a time)."""

    def notes(self) -> list[str]:
        """What the operator should hear: the lost trials, redone or left with the offer."""
        if not self.lost:
            return []
        head = (
            "--retry-failed: redoing the trials lost to the infrastructure:"
            if self.retry_failed
            else "trials lost to the infrastructure (--resume --retry-failed redoes them):"
        )
        return [head, *(f"  {lost_line(r)}" for r in self.lost)]


def lost_line(row: dict[str, Any]) -> str:
    """``trial 3: worker process died during the trial (exit code -9)``."""
    return f"trial {row['trial']}: {str(row.get('reason', '')).removeprefix(INFRA_PREFIX)}"


def _done_rows(
    run_dir: Path, loaded: LoadedProtocol, seed: int, simulated: bool = False
) -> list[dict[str, Any]]:
    """summary.csv rows as written (text kept as is, so the rewrite is byte-identical), each
    checked against the trial it claims to be: a row that is not one of this run's trials,
    or is there twice, would mix data."""
    recorded = read_recorded(run_dir)
    path, expected = recorded.path, columns_of(loaded, simulated)
    if recorded.columns is not None and recorded.columns != expected:
        raise ConfigError(
            f"{path}:1: summary.csv is corrupt: its columns "
            f"{recorded.columns} are not this protocol's {expected}"
        )
    points = {tp.index: tp for tp in loaded.trials(seed)}
    rows: dict[int, dict[str, Any]] = {}
    for line, row in recorded.rows:
        index = _row_trial(path, line, row, points)
        if index in rows:
            raise ConfigError(
                f"{path}:{line}: summary.csv is corrupt: trial {index} has a "
                "second row; resuming would count it twice"
            )
        rows[index] = {**row, "trial": index}
    return [rows[i] for i in sorted(rows)]


def _row_trial(path: Path, line: int, row: dict[str, Any], points: dict[int, TrialPoint]) -> int:
    """The trial index of a summary row, checked against the run's trial at that index."""
    where = f"{path}:{line}: summary.csv is corrupt"
    text = row.get("trial") or ""
    if not text.isdigit() or int(text) not in points:
        raise ConfigError(
            f"{where}: trial = {text[:20]!r} is not one of the run's trials "
            f"(0 to {len(points) - 1})"
        )
    tp = points[int(text)]
    if None in row or any(v is None for v in row.values()):
        raise ConfigError(f"{where}: the row has a different number of fields than the header")
    if row.get("status") not in ("completed", "failed", "aborted"):
        raise ConfigError(
            f"{where}: status = {row.get('status')!r} is not completed, failed or aborted"
        )
    shown = {"repeat": tp.repeat, **tp.values}
    for name, value in shown.items():
        want = value if isinstance(value, str) else format_field(value)
        if row.get(name) != want:
            raise ConfigError(
                f"{where}: trial {tp.index} has {name} = {row.get(name)!r}, but "
                f"the run's trial {tp.index} has {name} = {want}"
            )
    return tp.index


def _same(what: str, path: str, recorded: str | None, now: str) -> None:
    if recorded != now:
        raise ConfigError(
            f"--resume: the {what} {path} changed since the run started "
            f"(sha256 {str(recorded)[:12]}"
            f"... then, {now[:12]}... now); a sweep cannot go on with a different {what}: "
            "start a new run"
        )


def _rig_of(manifest: RunManifest) -> RigFile:
    path = manifest.rig.path
    rig = RigFile() if path in (None, "<built-in sim>") else load_rig(path)[0]
    _same("rig", str(path), manifest.rig_sha256, rig_sha256(rig))
    return rig


def plan_resume(run_dir: Path, retry_failed: bool = False) -> ResumePlan:
    """Check the run can be resumed and work out which trials are left (holds the run's lock);
    ``retry_failed``: also the trials the infrastructure lost (their rows are dropped, their data
    set aside)."""
    run_dir = Path(run_dir)
    if not (run_dir / "manifest.json").exists():
        raise ConfigError(f"--resume {run_dir}: not a run directory (no manifest.json)")
    legacy = not (run_dir / LOCK_NAME).exists()  # a run from before the lock
    lock = RunLock.acquire(run_dir)
    try:
        return _plan(run_dir, legacy, lock, retry_failed)
    except BaseException:
        lock.release()
        raise


def _plan(run_dir: Path, legacy: bool, lock: RunLock, retry_failed: bool) -> ResumePlan:
    manifest = read_manifest(run_dir, f"--resume {run_dir}", checksums=True)
    if legacy and manifest.status == "running" and _owner_alive(manifest):
        raise ConfigError(f"--resume {run_dir}: the run is still running (pid {manifest.pid})")
    path = manifest.protocol_path
    if not path or not Path(path).is_file():
        hint = (
            ""
            if not path or Path(path).is_absolute()
            else (" (the run recorded it relative to the folder it started in: resume from there)")
        )
        raise ConfigError(f"--resume {run_dir}: the protocol {path} is no longer there{hint}")
    loaded = load_protocol(path, manifest.overrides or {})
    _same("protocol", path, manifest.protocol_sha256, loaded.sha256)
    rig = _rig_of(manifest)
    if manifest.n_trials is not None and manifest.n_trials != loaded.n_trials:
        raise ConfigError(
            f"--resume {run_dir}: manifest.json field 'n_trials' = "
            f"{manifest.n_trials}, but the protocol has {loaded.n_trials} trials"
        )
    seed = manifest.seed
    done = _done_rows(run_dir, loaded, seed, rig.simulated)
    lost = [r for r in done if is_infrastructure(r.get("reason"))]
    if retry_failed:
        done = [r for r in done if not is_infrastructure(r.get("reason"))]
    finished = {r["trial"] for r in done}
    todo = [tp for tp in loaded.trials(seed) if tp.index not in finished]
    if not todo:
        offer = (
            f"; lost to the infrastructure: {'; '.join(lost_line(r) for r in lost)} "
            "(--retry-failed redoes them)"
            if lost
            else " (sglab report rebuilds its reports)"
        )
        raise ConfigError(
            f"--resume {run_dir}: nothing to resume: all {loaded.n_trials} trials have ended{offer}"
        )
    return ResumePlan(run_dir, manifest, loaded, rig, done, todo, lost, retry_failed, lock)


def _owner_alive(manifest: RunManifest) -> bool:
    """True when the process that started the run still exists on this machine."""
    pid = manifest.pid
    if pid is None:
        return False
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    return pid != os.getpid()


def _set_aside(run_dir: Path, todo: list[TrialPoint]) -> list[str]:
    """Move what unfinished trials wrote to ``interrupted/NNN-<k>/``; nothing is deleted."""
    moved = []
    for tp in todo:
        src = trial_dir(run_dir, tp.index)
        if not src.exists():
            continue
        k = 1
        while (dst := run_dir / "interrupted" / f"{tp.index:03d}-{k}").exists():
            k += 1
        dst.parent.mkdir(exist_ok=True)
        shutil.move(str(src), str(dst))
        moved.append(str(dst.relative_to(run_dir)))
    return moved


def resume_run(plan: ResumePlan, options: RunOptions) -> Run:
    """Run the trials left; the manifest records the resume and is finished as for a new run."""
    rig, loaded = plan.rig, plan.loaded
    require_operator(loaded, rig, options.operator)
    lock = plan.lock or RunLock.acquire(plan.run_dir)
    try:
        executor = make_executor(
            options.workers,
            options.executor,
            options.scheduler,
            rig,
            options.operator,
            options.observer,
        )
    except BaseException:
        lock.release()
        raise

    def open_run() -> RunExecutor:
        try:
            moved = _set_aside(plan.run_dir, plan.todo)
            writer = RunWriter.reopen(plan.run_dir, plan.manifest, lock)
        except BaseException:
            lock.release()
            raise
        resume = ResumeRecord(
            at_utc=datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z"),
            previous_status=plan.manifest.status,
            trials_left=len(plan.todo),
            set_aside=moved,
            retried=[r["trial"] for r in plan.lost] if plan.retry_failed else [],
        )
        writer.update_manifest(
            resumed=[*(plan.manifest.resumed or []), resume],
            executor=ExecutorRecord(kind=options.executor, workers=executor.workers),
        )
        return RunExecutor(
            loaded,
            rig,
            writer,
            plan.manifest.seed,
            executor,
            options.observer,
            plan.done_rows,
            options.record_video,
            options.fault,
        )

    return start_and_drive(executor, open_run, loaded, plan.todo)
