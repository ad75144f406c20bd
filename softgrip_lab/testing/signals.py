"""Deliver a signal to ``sglab`` at a named moment of a run: the signal-at-every-phase harness.

``python -m softgrip_lab.testing.signals PHASE SIGNAL N [--group] -- ARGS...`` runs ``sglab ARGS``
and sends SIGNAL (``SIGINT``, ``SIGTERM``, ...) to the process (``--group``: to its whole process
group, as a terminal's Ctrl-C does) the N-th time the run reaches PHASE:

* ``startup``, ``checks``, ``run_dir``, ``trial``, ``report``, ``shutdown``: the runtime's
  checkpoints (:func:`softgrip_lab.core.interrupts.checkpoint`);
* ``tick``: the N-th valve command, inside a tick, and ``vent``: the N-th vent, just before the
  valves vent (both need the ``signal_valves`` driver below in the rig);
* ``figure``: inside the drawing of a report page, under the report's ``except Exception``.

The ``signal_valves`` driver is the twin's valves that also log every command to the file named
by its ``log`` field (``duty F1 F2``, ``vent``, ``signal``), so that a test can see the valves
were vented after the signal.
"""

from __future__ import annotations

import os
import signal
import sys
from collections import Counter
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from softgrip_lab.core import interrupts
from softgrip_lab.devices.driver_registry import register_driver
from softgrip_lab.sim.drivers import SimValves
from softgrip_lab.sim.env import SimEnv

_ARMED: dict[str, Any] = {}
_COUNTS: Counter[str] = Counter()


def arm(phase: str, signum: int, nth: int = 1, group: bool = False) -> None:
    """Send ``signum`` the ``nth`` time the run reaches ``phase`` (once)."""
    _ARMED.update(phase=phase, signum=signum, nth=nth, group=group)
    _COUNTS.clear()
    if _checkpoint_hook not in interrupts.PHASE_HOOKS:
        interrupts.PHASE_HOOKS.append(_checkpoint_hook)
    if phase == "figure":
        _wrap_report_pages()


def reached(phase: str) -> bool:
    """Count ``phase``; deliver the armed signal when this is its moment. True if delivered."""
    _COUNTS[phase] += 1
    if _ARMED.get("phase") != phase or _COUNTS[phase] != _ARMED["nth"]:
        return False
    if _ARMED["group"]:
        os.killpg(os.getpgrp(), _ARMED["signum"])
    else:
        os.kill(os.getpid(), _ARMED["signum"])
    return True


def _checkpoint_hook(phase: str) -> None:
    reached(phase)


def _wrap_report_pages() -> None:
    """Deliver the signal inside the first report page's drawing (under its ``except``)."""
    from softgrip_lab.report import pdf

    guard = pdf._guard

    def signalled_guard(view: Any, what: str, build: Any) -> Any:
        def build_after_signal() -> Any:
            reached("figure")
            return build()

        return guard(view, what, build_after_signal)

    pdf._guard = signalled_guard


class SignalValves(SimValves):
    """The twin's valves, logging every command; the armed signal fires at a tick or a vent."""

    def __init__(self, world: Any, log: Path | None) -> None:
        super().__init__(world)
        self.log = log

    def _write(self, line: str) -> None:
        if self.log is not None:
            with open(self.log, "a", encoding="utf-8") as fh:
                fh.write(line + "\n")

    def set_duty(self, duty_pct: Mapping[str, float]) -> None:
        """Command the duties; the armed ``tick`` signal arrives in the middle of it."""
        if reached("tick"):
            self._write("signal")
        super().set_duty(duty_pct)
        self._write("duty " + " ".join(f"{duty_pct[f]:g}" for f in sorted(duty_pct)))

    def vent(self) -> None:
        """Vent; the armed ``vent`` signal arrives just before the valves are told."""
        if reached("vent"):
            self._write("signal")
        super().vent()
        self._write("vent")


@register_driver("valves", "signal_valves")
def _signal_valves(spec: dict[str, Any], env: SimEnv) -> SignalValves:
    log = spec.get("log")
    return SignalValves(env.world(), Path(log) if log else None)


def main(argv: list[str] | None = None) -> None:
    """``PHASE SIGNAL N [--group] -- ARGS...``: arm, then run ``sglab ARGS``."""
    args = list(sys.argv[1:] if argv is None else argv)
    split = args.index("--")
    head, rest = args[:split], args[split + 1 :]
    arm(head[0], signal.Signals[head[1]], int(head[2]), group="--group" in head)
    sys.argv = ["sglab", *rest]
    from softgrip_lab.cli import main as sglab_main

    sglab_main()


if __name__ == "__main__":
    main()
