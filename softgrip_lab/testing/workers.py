"""A machine that loses its worker processes: the executor and resume tests' stand-in.

:data:`LONG_AND_SHORT` is a sweep whose trial 1 is long and the others short; run with two
workers and :class:`KillEveryWorker` as the observer, trial 1 dies with its worker (a trial
lost to the infrastructure) while the others complete.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from typing import Any

LONG_AND_SHORT = """
name: long_and_short
parameters: {hold_s: 1}
sweep:
  grid: {hold_s: [1, 300, 1, 1]}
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
