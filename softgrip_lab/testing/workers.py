"""A machine that loses its worker processes: the executor and resume tests' stand-in.

:data:`LONG_AND_SHORT` is a sweep whose trial 1 is long (17,000 ticks) and the others short; run
with two workers, :class:`KillEveryWorker` as the observer and :class:`StallsMidTrial` on trial 1
(so that its worker is certainly mid-trial when trial 0's result is back), trial 1 dies with its
worker (a trial lost to the infrastructure) while the others complete.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from softgrip_lab.data.writer import TrialWriter

LONG_AND_SHORT = """
name: long_and_short
parameters: {hold_s: 1}
sweep:
  grid: {hold_s: [1, 1700, 1, 1]}
steps:
  - {kind: wait, id: hold, duration_s: "${hold_s}"}
measures:
  t_end_s: {signal: t_s, reduce: last}
"""


class KillEveryWorker:
    """An observer that SIGKILLs every worker process when the first trial has finished: the
    one that ran it is idle then, the other is in the middle of the long trial 1.

    With ``stalled`` (a :class:`StallsMidTrial`'s ``flag``), it first waits for that file: the
    trial has then certainly started in its worker (a worker still starting up, as under a
    fork server on a busy machine, would hand its trial on to a fresh one instead)."""

    def __init__(self, stalled: Path | None = None, wait_s: float = 120.0) -> None:
        self.killed: list[int] = []
        self.finished: list[int] = []
        self.stalled, self.wait_s = stalled, wait_s

    def trial_started(self, tp: Any) -> None:
        """Nothing to do."""

    def step_started(self, tp: Any, label: str, t_s: float) -> None:
        """Not reported by worker processes."""

    def trial_finished(self, tp: Any, outcome: Any, done: int) -> None:
        """Kill the workers once."""
        self.finished.append(done)
        if not self.killed:
            deadline = time.monotonic() + self.wait_s
            while (
                self.stalled is not None
                and not self.stalled.exists()
                and time.monotonic() < deadline
            ):
                time.sleep(0.01)
            for child in multiprocessing.active_children():
                assert child.pid is not None  # an active child has been started
                self.killed.append(child.pid)
                os.kill(child.pid, signal.SIGKILL)


@dataclass(frozen=True)
class StallsMidTrial:
    """Fault injection (a job's ``fault``): trial ``trial`` stops after ``rows`` sample rows and
    waits, in its worker process, to be killed; so a worker killed by :class:`KillEveryWorker`
    is in the middle of that trial however busy the machine is. Gives up after ``limit_s``."""

    trial: int
    flag: str | None = None
    """A file created when the stall begins (for :class:`KillEveryWorker`'s ``stalled``)."""
    rows: int = 20
    limit_s: float = 120.0

    def __call__(self, writer: TrialWriter, index: int) -> None:
        """Arm the stall on ``writer`` when it writes trial ``trial``."""
        if index != self.trial:
            return
        if multiprocessing.parent_process() is None:  # in the test's own process it would hang
            raise RuntimeError("StallsMidTrial stalls a worker process: run with --workers 2")
        writer._write = _stalling(writer._write, self.rows, self.limit_s, self.flag)


def _stalling(
    write: Callable[[str], int], rows: int, limit_s: float, flag: str | None
) -> Callable[[str], int]:
    left = [rows]

    def write_then_stall(text: str) -> int:
        left[0] -= 1
        if left[0] < 0:
            if flag is not None:
                Path(flag).touch()
            deadline = time.monotonic() + limit_s
            while time.monotonic() < deadline:
                time.sleep(0.05)
            raise RuntimeError(f"StallsMidTrial: nobody killed this worker within {limit_s:g} s")
        return write(text)

    return write_then_stall


#: A rig that lets a trial run 24 h (simulated), for :func:`long_trials`.
PATIENT_RIG = "name: patient\nlimits: {max_trial_s: 86400}\n"


def long_trials(holds: list[int]) -> str:
    """A sweep over ``hold_s`` whose trials wait 8 x ``hold_s`` s: at 3600, 8 h of simulated
    time (half a minute or more of CPU), still running whenever a test or a bench acts."""
    steps = '  - {kind: wait, duration_s: "${hold_s}"}\n' * 8
    return (
        f"name: long_trials\nparameters: {{hold_s: 1}}\nsweep:\n  grid: {{hold_s: {holds}}}\n"
        f"steps:\n{steps}"
    )


def descendants(pid: int) -> set[int]:
    """Every process below ``pid``, read from /proc (Linux; no psutil needed)."""
    parents: dict[int, int] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            parents[int(stat.parent.name)] = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
    found: set[int] = set()
    frontier = {pid}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier} - found
        found |= frontier
    return found


def running(pid: int) -> bool:
    """True while ``pid`` runs (a zombie waiting for its reaper counts as gone)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False
