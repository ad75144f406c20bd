"""``sglab check``: a lab's CI for its own protocols.

Each protocol is validated against its rig (as ``sglab run`` would), then run on the rig's
twin (:func:`~softgrip_lab.run.rehearsal.twin_of`: same timing, gains, limits and twin
parameters, every device simulated) with its ``expect:`` checks. Its ``check: {trials:}``
section says how much of the sweep runs: ``one_per_point`` (the default: one trial per sweep
point, with its first ``vary:`` draw, numbered and seeded as the check run's own trials 0, 1,
...) or ``all`` (the sweep as ``sglab run`` runs it, same seeds). The outcome is one of
``ok``, ``invalid`` (a located problem), ``failed`` (a trial or the run failed) and
``expectation failed``.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from softgrip_lab.core.errors import ConfigError, SglabError, ValidationFailed
from softgrip_lab.data.expect_events import expect_failures_in
from softgrip_lab.preflight.limit_gate import load_checked
from softgrip_lab.protocol.loader import LoadedProtocol
from softgrip_lab.rig.rigfile import load_rig
from softgrip_lab.run.rehearsal import twin_of
from softgrip_lab.run.runner import Run, RunOptions, run_loaded

Outcome = Literal["ok", "invalid", "failed", "expectation failed"]
OUTCOMES: tuple[Outcome, ...] = ("ok", "invalid", "failed", "expectation failed")
PROTOCOL_SUFFIXES = (".yaml", ".yml")
RIG_FOLDER = "rigs"
"""Folders of this name hold rig files (``rigs/sim.yaml`` beside the protocols), not protocols."""
MAX_DETAIL_LINES = 10


@dataclass(frozen=True)
class CheckResult:
    """How one protocol fared: its outcome, the wall time it took (s), and why."""

    path: Path
    outcome: Outcome
    seconds: float
    message: str = ""
    run_dir: Path | None = None
    trials: int = 0

    @property
    def passed(self) -> bool:
        """True for ``ok``."""
        return self.outcome == "ok"

    def line(self) -> str:
        """The one line ``sglab check`` prints: outcome, time, path, trials run."""
        ran = f" ({self.trials} trial{'s' if self.trials != 1 else ''})" if self.trials else ""
        return f"{self.outcome:<18} {self.seconds:7.1f} s  {self.path}{ran}"


def protocol_paths(paths: Iterable[Path]) -> list[Path]:
    """The protocol files of ``paths``: files as given; folders searched recursively for
    ``*.yaml`` and ``*.yml``, in name order, skipping ``rigs/`` folders. ConfigError for a
    path that does not exist or a folder without protocols."""
    found: list[Path] = []
    for path in paths:
        if path.is_file():
            found.append(path)
        elif path.is_dir():
            inside = sorted(
                p
                for p in path.rglob("*")
                if p.suffix in PROTOCOL_SUFFIXES
                and p.is_file()
                and RIG_FOLDER not in p.relative_to(path).parts[:-1]
            )
            if not inside:
                raise ConfigError(f"{path}: no protocol files (*.yaml, *.yml) in this folder")
            found.extend(inside)
        else:
            raise ConfigError(f"{path}: no such file or folder")
    return list(dict.fromkeys(found))


def limited(loaded: LoadedProtocol) -> LoadedProtocol:
    """The protocol with the trials its ``check:`` section asks for: every trial, or one per
    sweep point (one repeat, the first ``vary:`` draw)."""
    section = loaded.model.check
    if section is not None and section.trials == "all":
        return loaded
    model = loaded.model
    if model.vary is not None:
        model = model.model_copy(update={"vary": model.vary.model_copy(update={"samples": 1})})
    return dataclasses.replace(loaded, repeats=1, model=model)


def _clock() -> float:
    return time.monotonic()


def _run_problems(run: Run) -> str:
    """Why a run failed: the manifest's reason, then each failed trial's."""
    lines = [run.manifest.reason or f"the run {run.status}"]
    summary = run.summary
    if not summary.empty and "status" in summary:
        for _, row in summary[summary["status"] != "completed"].iterrows():
            lines.append(f"trial {row['trial']}: {row['status']}: {row['reason']}")
    return "\n".join(lines)


def check_protocol(
    path: Path, rig: Path | None, root: Path, workers: int = 1, seed: int = 0
) -> CheckResult:
    """Validate ``path`` against ``rig`` (default: its own), run it on that rig's twin under
    ``root`` and judge its ``expect:`` checks. An interrupt is not caught."""
    start = _clock()

    def result(outcome: Outcome, message: str = "", run: Run | None = None) -> CheckResult:
        trials = len(run.summary) if run is not None else 0
        where = run.dir if run is not None else None
        return CheckResult(path, outcome, _clock() - start, message, where, trials)

    try:
        rig_file, rig_path = load_rig(rig, path)
        loaded = limited(load_checked(path, rig_file, rig_path))
    except SglabError as exc:  # a located problem of the protocol, or of its rig
        return result("invalid", str(exc))
    try:
        run = run_loaded(
            loaded, twin_of(rig_file), rig_path, root=root, options=RunOptions(seed, workers)
        )
    except ValidationFailed as exc:  # the twin's own design gate
        return result("invalid", str(exc))
    except SglabError as exc:
        return result("failed", f"{type(exc).__name__}: {exc}")
    if run.status != "completed":
        return result("failed", _run_problems(run), run)
    failures = expect_failures_in(run.dir)
    if failures:
        return result("expectation failed", "\n".join(map(str, failures)), run)
    return result("ok", "", run)


def check_all(
    paths: Sequence[Path],
    rig: Path | None,
    root: Path,
    workers: int = 1,
    report: Callable[[CheckResult], None] | None = None,
) -> list[CheckResult]:
    """Check every protocol of ``paths`` in turn; ``report(result)`` is told of each as it ends."""
    results = []
    for path in protocol_paths(paths):
        results.append(check_protocol(path, rig, root, workers))
        if report is not None:
            report(results[-1])
    return results


def summary_line(results: Sequence[CheckResult]) -> str:
    """``5 protocols: 3 ok, 1 invalid, 1 expectation failed``."""
    counts = [(o, sum(r.outcome == o for r in results)) for o in OUTCOMES]
    shown = ", ".join(f"{n} {o}" for o, n in counts if n)
    return f"{len(results)} protocol{'s' if len(results) != 1 else ''}: {shown or 'none'}"


def details(result: CheckResult) -> list[str]:
    """The first lines of why a protocol did not pass, indented, for the terminal."""
    lines = result.message.splitlines()
    shown = [f"  {line}" for line in lines[:MAX_DETAIL_LINES]]
    if len(lines) > MAX_DETAIL_LINES:
        shown.append(f"  ... and {len(lines) - MAX_DETAIL_LINES} more lines")
    return shown
