"""The valve board driver: :class:`ValveBoard` implements ``Valves`` over the line protocol.

Every command waits for the ``OK`` with its own seq; corrupt replies and ``ERR <seq> crc`` are
resent (``retries`` times), stale and garbage lines skipped. A heartbeat thread keeps the
board's watchdog fed while the host is alive. A broken link ends in a vent attempt and a
DeviceError; :meth:`ValveBoard.ensure_connected` (between trials) reconnects with backoff.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Self

from softgrip_lab.core.errors import ConfigError, DeviceError
from softgrip_lab.devices.valveboard.factory import check_settings
from softgrip_lab.devices.valveboard.protocol import Ready, Reply, Status, format_duty, parse_status
from softgrip_lab.devices.valveboard.serial_line import LinkLost, SerialLine
from softgrip_lab.devices.valveboard.session import BoardReset, LinkStats, Session

log = logging.getLogger(__name__)

BACKOFF_FIRST_S = 0.1
BACKOFF_MAX_S = 2.0


class ValveBoard:
    """The softgrip valve board on ``port`` (a device, a pty path, ``socket://``, ``loop://``)."""

    def __init__(
        self,
        port: str,
        baud: int = 115200,
        channels: Sequence[str] = ("F1", "F2"),
        timeout_s: float = 0.05,
        retries: int = 3,
        ready_timeout_s: float = 3.0,
        heartbeat_s: float = 0.1,
        watchdog_ms: int = 300,
        *,
        reconnect_max_s: float = 10.0,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        check_settings(
            baud, channels, timeout_s, retries, ready_timeout_s, heartbeat_s, watchdog_ms
        )
        self.port, self.baud, self.channels = port, baud, tuple(channels)
        self.timeout_s, self.retries, self.ready_timeout_s = timeout_s, retries, ready_timeout_s
        self.heartbeat_s, self.watchdog_ms = heartbeat_s, watchdog_ms
        self.reconnect_max_s, self._sleep = reconnect_max_s, sleep
        self.stats = LinkStats()
        self.firmware = ""
        self.board_channels: tuple[str, ...] = ()
        self.heartbeat_error: DeviceError | None = None
        self._who = f"valve board on {port}"
        self._session: Session | None = None
        self._fault = "not connected"
        self._closed = False
        self._seq = 0
        self._lock = threading.RLock()
        self._hb_stop, self._hb_paused = threading.Event(), threading.Event()
        self._connect()
        self._hb = threading.Thread(
            target=self._heartbeat_loop, daemon=True, name=f"valve-board-heartbeat {port}"
        )
        self._hb.start()

    # --- the Valves interface -------------------------------------------------------------

    def set_duty(self, duty_pct: Mapping[str, float]) -> None:
        """Command duties (%), clamped to 0..100 like the simulated valves."""
        args = [f"{ch}={format_duty(d)}" for ch, d in self._checked(duty_pct).items()]
        if args:
            self._call("D", args)

    def vent(self) -> None:
        """0 % on every channel (and re-arm a tripped watchdog); on a dead link: DeviceError."""
        self._call("V")

    def close(self) -> None:
        """Stop the heartbeat, vent, close the port (once); a failed vent on a live link raises."""
        if self._closed:
            return
        self._hb_stop.set()
        if self._hb.is_alive() and threading.current_thread() is not self._hb:
            self._hb.join(timeout=5.0)
        with self._lock:
            try:
                if self._session is not None:
                    self._call("V")
            finally:
                self._closed = True
                self._drop("closed")

    def __enter__(self) -> Self:
        """The board itself."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close (vent) on leaving the block."""
        self.close()

    # --- beyond the interface -------------------------------------------------------------

    def status(self) -> Status:
        """The board's duties, watchdog state and period, and firmware version."""
        return parse_status(self._call("S"))

    def pause_heartbeat(self) -> None:
        """Stop feeding the watchdog (tests; a host that hangs)."""
        self._hb_paused.set()

    def resume_heartbeat(self) -> None:
        """Feed the watchdog again."""
        self._hb_paused.clear()

    def ensure_connected(self) -> None:
        """Between trials: check the board answers (re-arm a trip), else reconnect."""
        with self._lock:
            if self._closed:
                raise DeviceError(f"{self._who}: closed")
            if self._session is not None:
                try:
                    tripped = self.status().watchdog == "tripped"
                except DeviceError as exc:
                    log.warning("%s; reconnecting", exc)
                else:
                    if tripped:
                        self.vent()
                    return
            self.reconnect()

    def reconnect(self) -> None:
        """Reopen the port, waiting 0.1, 0.2, 0.4 ... s (at most 2 s) before each attempt."""
        with self._lock:
            if self._closed:
                raise DeviceError(f"{self._who}: closed")
            self._drop("reconnecting")
            waited, delay, attempts = 0.0, BACKOFF_FIRST_S, 0
            last: DeviceError | None = None
            while attempts == 0 or waited + delay <= self.reconnect_max_s:
                self._sleep(delay)
                waited, attempts = waited + delay, attempts + 1
                try:
                    self._connect()
                except DeviceError as exc:
                    last = exc
                    delay = min(2 * delay, BACKOFF_MAX_S)
                    continue
                self.stats.reconnects += 1
                return
            raise DeviceError(
                f"{self._who}: gave up reconnecting after {attempts} attempts "
                f"over {waited:.1f} s: {last}"
            ) from last

    # --- connecting -----------------------------------------------------------------------

    def _connect(self) -> None:
        """Open the port, wait for READY (the board resets on open), set the watchdog, vent."""
        with self._lock:
            line = SerialLine(self.port, self.baud, min(0.01, self.timeout_s))
            self._session = Session(
                line,
                self._who,
                self.timeout_s,
                self.retries,
                self.watchdog_ms,
                self.stats,
                self._seq,
            )
            try:
                self._setup(self._await_ready(self._session))
            except DeviceError:
                self._drop("connection failed")
                raise
            self._fault = ""

    def _await_ready(self, session: Session) -> Ready:
        """The READY line; a board that did not reset on open (never prints it) is asked S."""
        ready = session.await_ready(self.ready_timeout_s)
        if ready is not None:
            return ready
        try:
            st = parse_status(session.transact("S"))
        except DeviceError as exc:
            raise DeviceError(
                f"{self._who}: no READY line within {self.ready_timeout_s:g} s of opening the port "
                f"and no answer to a status query ({self.stats.garbage} garbage lines so far); "
                f"is the valve_board sketch flashed and the baud rate {self.baud}?"
            ) from exc
        return Ready(st.firmware, tuple(st.duty), st.watchdog_ms)

    def _setup(self, ready: Ready) -> None:
        """Check the channels, set the watchdog period, vent: a known state."""
        missing = [ch for ch in self.channels if ch not in ready.channels]
        if missing:
            raise DeviceError(
                f"{self._who}: the board has channels {','.join(ready.channels)}; "
                f"{','.join(missing)} missing"
            )
        self.firmware, self.board_channels = ready.firmware, ready.channels
        assert self._session is not None
        self._session.transact("W", [f"ms={self.watchdog_ms}"])
        self._session.transact("V")

    def _drop(self, reason: str) -> None:
        """Close the port (if open); later calls fail with ``reason``."""
        if self._session is not None:
            self._seq = self._session.seq  # a fresh seq range: stale replies never match
            self._session.line.close()
            self._session = None
            self._fault = reason

    # --- commands ---------------------------------------------------------------------------

    def _checked(self, duty_pct: Mapping[str, float]) -> dict[str, float]:
        """Duties for known channels, finite, clamped to 0..100 %."""
        out: dict[str, float] = {}
        for ch, value in duty_pct.items():
            if ch not in self.channels:
                raise ConfigError(
                    f"{self._who}: unknown channel {ch!r}; channels: {', '.join(self.channels)}"
                )
            v = float(value)
            if not math.isfinite(v):
                raise ConfigError(f"{self._who}: duty for {ch} must be finite, got {value!r}")
            out[ch] = min(100.0, max(0.0, v))
        return out

    def _call(self, letter: str, args: Sequence[str] = ()) -> Reply:
        """One command; a broken link: vent attempt, then DeviceError from pyserial's error."""
        with self._lock:
            if self._closed:
                raise DeviceError(f"{self._who}: closed")
            if self._session is None:
                raise self._no_link(letter)
            if letter == "V":
                self.stats.vent_attempts += 1
            try:
                return self._session.transact(letter, args)
            except LinkLost as exc:
                raise self._link_failed(letter, exc) from exc.__cause__
            except BoardReset as exc:
                self._drop(f"the board reset during {letter} {self._session.seq}")
                raise exc from None

    def _no_link(self, letter: str) -> DeviceError:
        """The error for a command with no open port."""
        if letter == "V":
            self.stats.vent_attempts += 1
            return DeviceError(
                f"{self._who}: cannot vent: {self._fault}; the board's watchdog "
                f"vents within {self.watchdog_ms} ms of the last command"
            )
        return DeviceError(f"{self._who}: {self._fault}; ensure_connected() reconnects")

    def _link_failed(self, letter: str, exc: LinkLost) -> DeviceError:
        """After a link error: try to vent on the same port, close it, describe it all."""
        assert self._session is not None
        what, cause = f"{letter} {self._session.seq}", exc.__cause__ or exc
        vented = letter != "V" and self._session.vent_once()
        self._drop(f"link lost during {what} ({cause})")
        after = (
            "vented"
            if vented
            else (f"vent attempt failed; the board's watchdog vents within {self.watchdog_ms} ms")
        )
        return DeviceError(
            f"{self._who}: link lost during {what}: {cause}; {after}; ensure_connected() reconnects"
        )

    # --- heartbeat --------------------------------------------------------------------------

    def _heartbeat_loop(self) -> None:
        """Send H whenever no command went out for ``heartbeat_s``, until closed."""
        while not self._hb_stop.is_set():
            session = self._session
            idle = time.monotonic() - (session.line.last_write_s if session else 0.0)
            if idle < self.heartbeat_s:
                self._hb_stop.wait(self.heartbeat_s - idle)
            elif self._hb_paused.is_set() or session is None:
                self._hb_stop.wait(self.heartbeat_s)
            else:
                self._beat()

    def _beat(self) -> None:
        """One heartbeat, unless a command went out while waiting for the lock."""
        with self._lock:
            session = self._session
            if session is None or self._closed or self._hb_paused.is_set():
                return
            if time.monotonic() - session.line.last_write_s < self.heartbeat_s:
                return
            try:
                self._call("H")
                self.stats.heartbeats += 1
            except DeviceError as exc:
                self.heartbeat_error = exc
                log.warning("heartbeat failed: %s", exc)
            else:
                return
        self._hb_stop.wait(self.heartbeat_s)  # a silent board: don't hammer it
