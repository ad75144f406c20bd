"""One open connection to the valve board: numbered commands, their replies, resends.

A command is resent (same seq: every command is idempotent) after a timeout, a corrupt reply or
an ``ERR`` that means the wire mangled it; garbage and stale replies (old seqs) are skipped.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

from softgrip_lab.core.errors import DeviceError
from softgrip_lab.devices.valveboard.protocol import (
    REASONS,
    CrcMismatch,
    ProtocolError,
    Ready,
    Reply,
    encode_command,
    find_ready,
    next_seq,
    parse_reply,
    unframe,
)
from softgrip_lab.devices.valveboard.serial_line import SerialLine

_RESENDABLE = frozenset({"crc", "syntax", "overflow"})  # our lines are well-formed: the wire broke


class BoardReset(DeviceError):
    """A READY line arrived mid-command: the board rebooted, so every valve is vented."""


@dataclass
class LinkStats:
    """What the link went through: counters for logs and tests."""

    commands: int = 0
    resends: int = 0
    timeouts: int = 0
    corrupt: int = 0
    garbage: int = 0
    stale: int = 0
    heartbeats: int = 0
    vent_attempts: int = 0
    reconnects: int = 0


@dataclass
class Session:
    """Commands and replies over one open port; ``seq`` carries on across sessions."""

    line: SerialLine
    who: str
    timeout_s: float
    retries: int
    watchdog_ms: int
    stats: LinkStats
    seq: int = 0

    def await_ready(self, timeout_s: float) -> Ready | None:
        """The board's READY line, skipping boot noise; None if none came in time."""
        deadline = time.monotonic() + timeout_s
        while (raw := self.line.read_line(deadline)) is not None:
            ready = find_ready(raw)
            if ready is not None:
                return ready
            self.stats.garbage += 1
        return None

    def transact(self, letter: str, args: Sequence[str] = ()) -> Reply:
        """Send a command until its OK arrives; DeviceError when the board refuses or is mute."""
        self.seq = seq = next_seq(self.seq)
        what, raw, tally = f"{letter} {seq}", encode_command(letter, seq, args), Counter[str]()
        self.stats.commands += 1
        for attempt in range(self.retries + 1):
            if attempt:
                self.stats.resends += 1
            self.line.write(raw)
            got = self.await_reply(seq, what)
            if isinstance(got, str):
                tally[got] += 1
            elif got.ok:
                return got
            elif got.reason in _RESENDABLE:
                tally[f"ERR {got.reason}"] += 1
            else:
                raise self._refused(what, got.reason)
        raise DeviceError(self._no_reply(what, tally))

    def vent_once(self) -> bool:
        """One V, no resend (the link may be dying); True when the board confirmed it."""
        self.stats.vent_attempts += 1
        self.seq = seq = next_seq(self.seq)
        try:
            self.line.write(encode_command("V", seq))
            got = self.await_reply(seq, f"V {seq}")
        except DeviceError:
            return False
        return isinstance(got, Reply) and got.ok

    def await_reply(self, seq: int, what: str) -> Reply | str:
        """The reply to ``seq`` (or an ERR without seq), else why none came: timeout, corrupt."""
        deadline = time.monotonic() + self.timeout_s
        while (raw := self.line.read_line(deadline)) is not None:
            try:
                reply = parse_reply(unframe(raw))
            except ProtocolError as exc:
                if find_ready(raw) is not None:
                    raise BoardReset(
                        f"{self.who}: the board reset (READY line while waiting "
                        f"for {what}); its valves are vented"
                    ) from None
                if isinstance(exc, CrcMismatch):
                    self.stats.corrupt += 1
                    return "corrupt"
                self.stats.garbage += 1
                continue
            if reply.seq == seq or (not reply.ok and reply.seq is None):
                return reply
            self.stats.stale += 1
        self.stats.timeouts += 1
        return "timeout"

    def _no_reply(self, what: str, tally: Counter[str]) -> str:
        """The message when every try failed."""
        ms, tries = round(self.timeout_s * 1000), self.retries + 1
        if set(tally) == {"timeout"}:
            return f"{self.who}: no reply to {what} within {ms} ms ({tries} tries)"
        causes = ", ".join(f"{n} {cause}" for cause, n in tally.items())
        return f"{self.who}: no valid reply to {what} in {tries} tries of {ms} ms: {causes}"

    def _refused(self, what: str, reason: str) -> DeviceError:
        """The error for a command the board refused."""
        if reason == "tripped":
            return DeviceError(
                f"{self.who}: the board's watchdog tripped (no command for "
                f"{self.watchdog_ms} ms) and vented; vent() re-arms it"
            )
        return DeviceError(
            f"{self.who}: {what} refused: {reason} ({REASONS.get(reason, 'unknown reason')})"
        )
