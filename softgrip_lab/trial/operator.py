"""The operator who confirms ``prompt`` steps on a real rig, without ever holding up the loop.

An operator is a plain callable: ``operator(message)`` returns once the operator has confirmed,
and raises to refuse. The engine calls it in a helper thread, so while a prompt waits the tick
loop keeps running every controller, limit, contact detector and sample on time; the prompt
step polls the answer once per tick. A prompt that ends unanswered (its timeout, a limit, Ctrl-C)
leaves its call running, so the next prompt's call may overlap it.
"""

from __future__ import annotations

import os
import stat
import sys
import threading
from collections.abc import Callable, Iterator
from typing import IO

from softgrip_lab.core.errors import ConfigError, TrialFailed
from softgrip_lab.protocol.loader import LoadedProtocol
from softgrip_lab.rig.rigfile import RigFile

Operator = Callable[[str], None]


class OperatorAnswer:
    """The answer to one prompt: ``operator(message)`` runs in a helper thread (none: answered)."""

    def __init__(self, operator: Operator | None, message: str) -> None:
        self._done = threading.Event()
        self._error: BaseException | None = None
        if operator is None:
            self._done.set()
            return
        # a daemon: a prompt left unanswered (timeout, Ctrl-C) must not keep the process alive
        threading.Thread(
            target=self._ask, args=(operator, message), name="sglab-operator", daemon=True
        ).start()

    def _ask(self, operator: Operator, message: str) -> None:
        try:
            operator(message)
        except BaseException as exc:  # noqa: BLE001 - raised in the loop's thread by answered()
            self._error = exc
        finally:
            self._done.set()

    def answered(self) -> bool:
        """True once the operator has answered; raises, in the caller's thread, what it raised."""
        if not self._done.is_set():
            return False
        if self._error is not None:
            raise self._error
        return True


def require_operator(loaded: LoadedProtocol, rig: RigFile, operator: Operator | None) -> None:
    """Refuse, before anything moves, prompt steps on a real rig with no operator to answer."""
    if rig.simulated or operator is not None:
        return
    where = [
        f"steps[{i}]"
        for i, s in enumerate(loaded.model.steps)  # type: ignore[attr-defined]
        if s.kind == "prompt"
    ]
    if where:
        raise ConfigError(
            f"{loaded.path}: {', '.join(where)} (prompt) wait{'s' if len(where) == 1 else ''} for "
            f"the operator, and rig "
            f"'{rig.name}' runs on hardware (clock: realtime), but there is no operator to answer: "
            "run it with sglab run on an open stdin (a terminal or a pipe), or pass "
            "run_protocol(..., operator=...) (e.g. softgrip_lab.trial.operator.TerminalOperator())"
        )


class TerminalOperator:
    """Shows each prompt on stderr and takes one line of stdin (Enter; a pipe works too) as yes.

    One reader thread serves every prompt, so lines typed ahead count in order; a prompt still
    waiting when the next one starts (it timed out) gives up its turn. End of input fails the
    prompt instead of hanging.
    """

    def __init__(self, stdin: IO[str] | None = None, out: IO[str] | None = None) -> None:
        self._stdin = stdin if stdin is not None else sys.stdin
        self._out = out
        self._cond = threading.Condition()
        self._lines = 0  # lines read and not yet used by a prompt
        self._eof = False
        self._turn = 0
        self._reader: threading.Thread | None = None

    @classmethod
    def for_stdin(cls) -> TerminalOperator | None:
        """The operator on this process's stdin; None when nothing can ever be typed there
        (no stdin, closed, or a character device that is not a terminal, e.g. /dev/null)."""
        stdin = sys.stdin
        if stdin is None or stdin.closed:
            return None
        try:
            mode = os.fstat(stdin.fileno()).st_mode
        except (OSError, ValueError):  # not backed by a file descriptor (an in-process stream)
            return cls(stdin)
        if stat.S_ISCHR(mode) and not stdin.isatty():
            return None
        return cls(stdin)

    def __call__(self, message: str) -> None:
        """Show ``message`` and wait for a line; raise TrialFailed at the end of input."""
        with self._cond:
            self._turn += 1
            turn = self._turn
            self._cond.notify_all()
        print(f"{message}  [press Enter] ", end="", file=self._out or sys.stderr, flush=True)
        self._start_reader()
        with self._cond:
            self._cond.wait_for(lambda: self._turn != turn or self._lines > 0 or self._eof)
            if self._turn != turn:
                return  # superseded: its prompt has ended, the line is the next prompt's
            if self._lines > 0:
                self._lines -= 1
                return
        raise TrialFailed(f"prompt: no operator to confirm {message!r} (stdin is closed)")

    def _start_reader(self) -> None:
        with self._cond:
            if self._reader is None:
                self._reader = threading.Thread(target=self._read, name="sglab-stdin", daemon=True)
                self._reader.start()

    def _read(self) -> None:
        for n in self._newlines():
            with self._cond:
                self._lines += n
                self._cond.notify_all()
        with self._cond:
            self._eof = True
            self._cond.notify_all()

    def _newlines(self) -> Iterator[int]:
        """Lines per read. From the file descriptor when there is one: a thread blocked in the
        buffered reader would hold its lock, which the interpreter's shutdown waits for."""
        try:
            fd = self._stdin.fileno()
        except (OSError, ValueError):
            while self._stdin.readline():
                yield 1
            return
        partial = False
        while data := _read_chunk(fd):
            partial = not data.endswith(b"\n")
            yield data.count(b"\n")
        if partial:  # a last line without its newline still answers
            yield 1


def _read_chunk(fd: int) -> bytes:
    """The next bytes of ``fd``; none once it is closed, even from under the reader (EBADF):
    an operator who is gone is end of input, not a crash of the reader thread."""
    try:
        return os.read(fd, 4096)
    except OSError:
        return b""
