"""Interrupts: the signal handler ``sglab`` installs, the deferral that lets a vent finish first,
and the named checkpoints of a run (where tests deliver a signal at a known moment).

Signals are handled in the main thread only (Python runs handlers there). The first Ctrl-C,
SIGTERM or SIGHUP raises :class:`~softgrip_lab.core.errors.RunInterrupted`, which every exit path
turns into a vent, a finished manifest and exit 130; a second one vents every open rig at once
and exits. Inside :func:`deferred_signals` (a vent, a trial's cleanup, a manifest write) a signal
is held and delivered when the block ends, so that no vent is ever cut short.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from types import FrameType
from typing import Any

from softgrip_lab.core.errors import RunInterrupted, VentFailed

EXIT_INTERRUPTED = 130

#: The signals that stop a run: Ctrl-C, a process manager's SIGTERM, a closed terminal's SIGHUP.
INTERRUPT_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

PHASE_HOOKS: list[Callable[[str], None]] = []
"""Called with the name of every checkpoint a run passes (:func:`checkpoint`); tests register
hooks here (``softgrip_lab.testing.interrupts``) to deliver a signal at a known moment."""


def checkpoint(phase: str) -> None:
    """Tell the registered hooks that the run reached ``phase`` (startup, checks, run_dir,
    trial, report, shutdown)."""
    for hook in PHASE_HOOKS:
        hook(phase)


def signal_name(signum: int) -> str:
    """``SIGINT``, ``SIGTERM``, ...; the number when the signal has no name."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return str(signum)


def interrupt_message(signum: int) -> str:
    """What a manifest records: ``interrupted by the operator (Ctrl-C)``, ``(SIGTERM)``, ..."""
    name = "Ctrl-C" if signum == signal.SIGINT else signal_name(signum)
    return f"interrupted by the operator ({name})"


def interrupted(signum: int) -> RunInterrupted:
    """The exception a signal raises."""
    return RunInterrupted(interrupt_message(signum), signal=signal_name(signum))


_seen = 0


def on_signal(signum: int, frame: FrameType | None) -> None:
    """First signal: raise :class:`RunInterrupted` (vent, flush, manifest). Second: vent every
    open rig and exit 130 at once."""
    global _seen
    _seen += 1
    if _seen == 1:
        raise interrupted(signum)
    emergency_exit()


def emergency_exit() -> None:
    """Vent every open rig (no cleanup, no files), say so on stderr, exit 130 now."""
    rig = sys.modules.get("softgrip_lab.rig.assembly")  # not imported: no rig was ever opened
    failures: list[str] = rig.emergency_vent() if rig is not None else []
    text = (
        "sglab: second interrupt: valves vented, exiting now\n"
        if not failures
        else f"sglab: DANGER: emergency vent failed: {'; '.join(failures)}\n"
    )
    os.write(2, text.encode())  # not print(): the interrupted code may be inside a write
    os._exit(EXIT_INTERRUPTED)


def install(handler: Callable[[int, FrameType | None], Any] = on_signal) -> None:
    """Install ``handler`` for Ctrl-C, SIGTERM and SIGHUP (an ignored SIGHUP stays ignored:
    ``nohup``); main thread only."""
    global _seen
    _seen = 0
    for signum in INTERRUPT_SIGNALS:
        if signum == signal.SIGHUP and signal.getsignal(signum) == signal.SIG_IGN:
            continue
        signal.signal(signum, handler)


_holding = False


class _Hold:
    """One :func:`deferred_signals` block: the handlers it replaced and the signals it held."""

    def __init__(self) -> None:
        self.active = True
        self.held: list[int] = []
        self.previous: dict[int, Any] = {}
        self.raised: BaseException | None = None

    def record(self, signum: int, frame: FrameType | None) -> None:
        """The handler while the block runs; after it (a handler left behind), the old one's."""
        if self.active:
            self.held.append(signum)
            return
        handler = self.previous.get(signum, signal.SIG_DFL)
        if callable(handler):
            handler(signum, frame)
        else:
            signal.signal(signum, handler)
            signal.raise_signal(signum)

    def swap(self) -> None:
        """Install :meth:`record`; a signal that reaches the old handler meanwhile is kept."""
        for signum in INTERRUPT_SIGNALS:
            try:
                handler = signal.getsignal(signum)
                if handler in (None, signal.SIG_IGN):
                    continue
                self.previous[signum] = handler
                signal.signal(signum, self.record)
            except BaseException as exc:  # noqa: BLE001 - the old handler ran: raised at the end
                self.raised = self.raised or exc

    def restore(self, in_flight: BaseException | None) -> None:
        """Put the old handlers back, then deliver what was held (not over a vent failure)."""
        self.active = False
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        if isinstance(in_flight, VentFailed):
            return
        if self.raised is not None:
            raise self.raised
        if self.held:
            signal.raise_signal(self.held[0])  # the restored handler runs now, in this frame


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold interrupting signals until the block ends, then deliver the first one held.

    For a vent and what must follow it (the trial's ``trial_end``, the manifest): the vent
    completes, then the interrupt is honoured. Whatever handler is installed (sglab's, Python's
    default ``KeyboardInterrupt``, SIG_DFL) receives the signal afterwards. Nested blocks hold
    until the outermost ends; outside the main thread there is nothing to hold (Python runs
    handlers in the main thread only). A vent failure in flight is not replaced by the interrupt.
    """
    global _holding
    if _holding or threading.current_thread() is not threading.main_thread():
        yield
        return
    hold = _Hold()
    in_flight: BaseException | None = None
    try:
        _holding = True
        hold.swap()
        yield
    except BaseException as exc:
        in_flight = exc
        raise
    finally:
        _holding = False
        hold.restore(in_flight)
