"""A disk that fills up in the middle of one trial, in whichever process runs it.

:class:`DiskFillsUp` is a trial job's ``fault`` (``RunOptions(fault=...)``): it travels with the
job to the worker process, where it makes trial ``trial``'s samples.csv writes fail with ENOSPC
after ``rows`` rows, as a full disk does. With ``vent_log``, every vent of that process from then
on appends a line to that file (outside the run directory), so a test sees the worker vent.
"""

from __future__ import annotations

import errno
import os
from collections.abc import Callable
from dataclasses import dataclass

from softgrip_lab.data.writer import TrialWriter


@dataclass(frozen=True)
class DiskFillsUp:
    """Fault injection: trial ``trial``'s samples.csv runs out of space after ``rows`` rows."""

    trial: int
    rows: int = 10
    vent_log: str | None = None

    def __call__(self, writer: TrialWriter, index: int) -> None:
        """Arm the fault on ``writer`` when it writes trial ``trial``."""
        if index != self.trial:
            return
        writer._write = _filling(writer._write, self.rows)  # the samples' hot-path write
        if self.vent_log is not None:
            _log_vents(self.vent_log)


def _filling(write: Callable[[str], int], room: int) -> Callable[[str], int]:
    left = [room]

    def write_until_full(text: str) -> int:
        left[0] -= 1
        if left[0] < 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return write(text)

    return write_until_full


def _log_vents(path: str) -> None:
    """Record this process's vents in ``path`` (patched here, in the process running the trial)."""
    from softgrip_lab.rig.assembly import Rig

    safe_state = Rig.safe_state

    def vent(self: Rig) -> None:
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(f"{os.getpid()}\n")
        safe_state(self)

    Rig.safe_state = vent  # type: ignore[method-assign]
