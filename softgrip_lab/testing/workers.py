"""A machine that loses its worker processes: the executor and resume tests' stand-in.

:data:`LONG_AND_SHORT` is a sweep whose trial 1 is long (17,000 ticks: still running when
trial 0's result is back, with a margin of hundreds of milliseconds) and the others short; run with two
workers and :class:`KillEveryWorker` as the observer, trial 1 dies with its worker (a trial
lost to the infrastructure) while the others complete.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from pathlib import Path
from typing import Any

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
    one that ran it is idle then, the other is in the middle of the long trial 1."""

    def __init__(self) -> None:
        self.killed: list[int] = []
        self.finished: list[int] = []

    def trial_started(self, tp: Any) -> None:
        """Nothing to do."""

    def step_started(self, tp: Any, label: str, t_s: float) -> None:
        """Not reported by worker processes."""

    def trial_finished(self, tp: Any, outcome: Any, done: int) -> None:
        """Kill the workers once."""
        self.finished.append(done)
        if not self.killed:
            for child in multiprocessing.active_children():
                self.killed.append(child.pid)
                os.kill(child.pid, signal.SIGKILL)

#: A rig that lets a trial run 24 h (simulated), for :func:`long_trials`.
PATIENT_RIG = "name: patient\nlimits: {max_trial_s: 86400}\n"


def long_trials(holds: list[int]) -> str:
    """A sweep over ``hold_s`` whose trials wait 8 x ``hold_s`` s: at 3600, 8 h of simulated
    time (half a minute or more of CPU), still running whenever a test or a bench acts."""
    steps = '  - {kind: wait, duration_s: "${hold_s}"}\n' * 8
    return (f"name: long_trials\nparameters: {{hold_s: 1}}\nsweep:\n  grid: {{hold_s: {holds}}}\n"
            f"steps:\n{steps}")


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
