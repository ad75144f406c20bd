"""A Python emulator of the valve board firmware, served over a pty or a TCP socket.

Like the Arduino it stands for, it resets whenever a host opens the port (boot noise, then the
READY line), keeps running with its last duties when the host goes away (until its watchdog
vents), and offers fault injection for tests: garbage lines, corrupted replies and commands, a
silent board, a pulled cable, a slow boot, a tripped watchdog. Use it as a context manager::

    with BoardEmulator.pty() as board:
        valves = ValveBoard(board.url)
"""

from __future__ import annotations

import os
import queue
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, Self

from softgrip_lab.testing.valveboard.board import FIRMWARE_VERSION, BoardLogic
from softgrip_lab.testing.valveboard.links import Link, PtyLink, TcpLink

BOOT_NOISE = b"\x00\xf0\xfe\x7f\xff junk from the last sketch\r\n\x80\x81partial line, no newline"
DutyCallback = Callable[[dict[str, float]], None]


class BoardEmulator:
    """The valve board firmware on a thread, reachable at :attr:`url` (pty path or socket://)."""

    def __init__(
        self,
        make_link: Callable[[], Link],
        channels: Sequence[str] = ("F1", "F2"),
        watchdog_ms: int = 300,
        firmware: str = FIRMWARE_VERSION,
        ready_delay_s: float = 0.05,
        resets_on_open: bool = True,
        on_duty: DutyCallback | None = None,
    ) -> None:
        self._make_link = make_link
        self._logic = BoardLogic(channels, firmware, watchdog_ms)
        self._ready_delay_s = ready_delay_s
        self._resets_on_open = resets_on_open
        self._on_duty = on_duty
        self._lock = threading.Lock()
        self._ops: queue.Queue[tuple[Callable[[], None], threading.Event]] = queue.Queue()
        self._stop = threading.Event()
        self._garbage: list[bytes] = []
        self._corrupt_replies = self._corrupt_commands = 0
        self._silent = False
        self._t0 = time.monotonic()
        self._log: list[tuple[float, str, str]] = []
        self.boots = 0
        self._link: Link | None = make_link()
        self.url = self._link.url
        self._thread = threading.Thread(target=self._run, name="valve-board-emulator", daemon=True)
        self._thread.start()

    @classmethod
    def pty(cls, link: str | os.PathLike[str] | None = None, **kw: Any) -> BoardEmulator:
        """An emulator on a pty; the host opens ``link`` (a stable symlink) or the slave's name."""
        return cls(lambda: PtyLink(link), **kw)

    @classmethod
    def tcp(cls, port: int = 0, **kw: Any) -> BoardEmulator:
        """An emulator on ``socket://127.0.0.1:PORT`` (a free port unless given)."""
        first = TcpLink(port)
        fixed = first.port
        links = iter([first])
        return cls(lambda: next(links, None) or TcpLink(fixed), **kw)

    # --- what a test sees -------------------------------------------------------------

    def duties(self) -> dict[str, float]:
        """The duty per channel (%) the board is applying now."""
        with self._lock:
            return self._logic.duties()

    @property
    def watchdog(self) -> str:
        """The watchdog state: idle, armed or tripped."""
        with self._lock:
            return self._logic.watchdog

    @property
    def watchdog_ms(self) -> int:
        """The watchdog period (ms) in force."""
        with self._lock:
            return self._logic.watchdog_ms

    def received(self) -> list[str]:
        """Every command line received so far, in order."""
        with self._lock:
            return [text for _, kind, text in self._log if kind == "rx"]

    def events(self) -> list[str]:
        """Board events so far: boot, ready, watchdog tripped, host gone, disconnect."""
        with self._lock:
            return [text for _, kind, text in self._log if kind == "event"]

    def history(self) -> list[tuple[float, str, str]]:
        """Everything so far as (seconds since start, "rx" | "tx" | "event", text)."""
        with self._lock:
            return list(self._log)

    # --- fault injection --------------------------------------------------------------

    def inject_garbage(self, data: bytes = b"\xfe\xff~~ noise ~~\r\n") -> None:
        """Send ``data`` to the host before the next reply (or at once when idle)."""
        with self._lock:
            self._garbage.append(data)

    def corrupt_next_reply(self) -> None:
        """Flip a bit in the next reply's body, so its CRC fails."""
        self.corrupt_next_n(1)

    def corrupt_next_n(self, k: int) -> None:
        """Corrupt the next ``k`` replies."""
        with self._lock:
            self._corrupt_replies = k

    def corrupt_next_command(self, k: int = 1) -> None:
        """Corrupt the next ``k`` received commands (the board answers ``ERR <seq> crc``)."""
        with self._lock:
            self._corrupt_commands = k

    def go_silent(self, silent: bool = True) -> None:
        """Stop (or resume) replying; commands are still received and executed."""
        with self._lock:
            self._silent = silent

    def set_ready_delay(self, seconds: float) -> None:
        """Boot time before the READY line (``math.inf``: the board never comes up)."""
        with self._lock:
            self._ready_delay_s = seconds

    def trip_watchdog(self) -> None:
        """Trip the watchdog now (if armed), as if the host had gone quiet for its whole period."""
        self._in_thread(lambda: self._tick(ahead_s=self.watchdog_ms / 1000 + 0.002))

    def reset(self) -> None:
        """Reboot now, as after a brown-out: every valve vents, boot noise and READY follow."""
        self._in_thread(self._reboot_now)

    def disconnect(self) -> None:
        """Pull the cable: close the link, so the host's I/O raises; the board keeps running."""
        self._in_thread(self._drop_link)

    def restart(self) -> None:
        """Plug the cable back in at the same address; the next open boots the board."""
        self._in_thread(self._new_link)

    def close(self) -> None:
        """Stop the emulator and release the link."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._drop_link()

    def __enter__(self) -> Self:
        """The emulator itself."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Stop on leaving the block."""
        self.close()

    # --- the emulator thread ----------------------------------------------------------

    def _in_thread(self, op: Callable[[], None]) -> None:
        """Run ``op`` on the emulator thread (which owns the link) and wait for it."""
        done = threading.Event()
        self._ops.put((op, done))
        if not done.wait(timeout=2.0):
            raise RuntimeError("valve board emulator thread is not responding")

    def _run_ops(self) -> None:
        """Run the operations queued by the test's thread."""
        while not self._ops.empty():
            op, done = self._ops.get_nowait()
            op()
            done.set()

    def _drop_link(self) -> None:
        """Close the link (if any)."""
        if self._link is not None:
            self._link.close()
            self._link = None
            self._event("disconnect")

    def _new_link(self) -> None:
        """Open a fresh link at the same address."""
        self._drop_link()
        self._link = self._make_link()
        self.url = self._link.url

    def _event(self, text: str, kind: str = "event") -> None:
        """Append to the log."""
        with self._lock:
            self._log.append((time.monotonic() - self._t0, kind, text))

    def _run(self) -> None:
        """Wait for a host, serve it until it leaves or the link drops; repeat."""
        while not self._stop.is_set():
            self._run_ops()
            self._tick()
            link = self._link
            if link is None:
                self._stop.wait(0.005)
            elif link.peer(0.005):
                self._session(link)

    def _tick(self, ahead_s: float = 0.0) -> None:
        """Run the firmware's watchdog (``ahead_s``: as that much later)."""
        with self._lock:
            tripped = self._logic.tick(time.monotonic() + ahead_s)
        if tripped:
            self._event("watchdog tripped")
            self._duty_changed()

    def _session(self, link: Link) -> None:
        """One host connection: boot if the board resets on open, then serve commands."""
        self._event("host connected")
        if self._resets_on_open and not self._boot(link):
            return
        while not self._stop.is_set() and self._link is link:
            data = link.read(0.005)
            if data is None:
                self._event("host gone")
                return
            if link.take_reopened():
                self._event("host reopened")
                if self._resets_on_open and not self._boot(link):
                    return
                continue
            self._serve(link, data)
            self._run_ops()
            self._tick()

    def _reboot_now(self) -> None:
        """Reboot without a boot delay, telling a connected host."""
        if self._link is not None:
            self._send(self._link, self._power_on(self._link), corruptible=False)
            self._event("ready")

    def _power_on(self, link: Link) -> bytes:
        """The firmware's reset: vent, default watchdog, boot noise; returns the READY line."""
        with self._lock:
            ready = self._logic.boot(time.monotonic())
            self.boots += 1
        self._event("boot")
        self._duty_changed()
        link.write(BOOT_NOISE)
        return ready

    def _boot(self, link: Link) -> bool:
        """Reset, wait the boot time (input is lost, as in a bootloader), READY; False if cut."""
        ready = self._power_on(link)
        start = time.monotonic()
        while True:  # at least one read: the opening host's flush must not count as a reopen
            if self._stop.is_set() or self._link is not link or link.read(0.005) is None:
                return False
            link.take_reopened()  # that flush: this very boot answers it
            self._run_ops()
            if time.monotonic() - start >= self._ready_delay_s:
                break
        self._send(link, ready, corruptible=False)
        self._event("ready")
        return True

    def _serve(self, link: Link, data: bytes) -> None:
        """Feed received bytes to the firmware logic and send its replies."""
        with self._lock:
            before = self._logic.duties()
            replies = self._logic.feed(data, time.monotonic(), self._mangle)
            changed = self._logic.duties() != before
        for line, _ in replies:
            self._event(line.decode("ascii", "replace"), "rx")
        if changed:  # before the OK goes out: a host that got its OK sees the callback done
            self._duty_changed()
        for _, reply in replies:
            self._send(link, reply)
        self._flush_garbage(link)

    def _mangle(self, line: bytes) -> bytes:
        """A received line as the board sees it: corrupted while corrupt_next_command() lasts."""
        if not self._corrupt_commands:
            return line
        self._corrupt_commands -= 1
        return bytes([line[0] ^ 0x01]) + line[1:]  # D -> E: the CRC fails, the seq stays readable

    def _send(self, link: Link, reply: bytes, corruptible: bool = True) -> None:
        """Send a reply, after any queued garbage, unless silent; corrupt it if asked to."""
        self._flush_garbage(link)
        with self._lock:
            if self._silent:
                return
            if corruptible and self._corrupt_replies:
                self._corrupt_replies -= 1
                reply = bytes([reply[0] ^ 0x01]) + reply[1:]
        link.write(reply)
        self._event(reply.decode("ascii", "replace").strip(), "tx")

    def _flush_garbage(self, link: Link) -> None:
        """Write the garbage queued by :meth:`inject_garbage`."""
        with self._lock:
            garbage, self._garbage = self._garbage, []
        for chunk in garbage:
            link.write(chunk)

    def _duty_changed(self) -> None:
        """Tell the duty callback."""
        if self._on_duty is not None:
            self._on_duty(self.duties())
