"""The valve board firmware's logic in Python: what ``valve_board.ino`` does, with time passed in.

:class:`BoardLogic` is pure (no threads, no I/O), so the emulator serves it over a pty or a
socket and tests can drive it directly. Keep it in step with the sketch, byte for byte.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from softgrip_lab.devices.valveboard.protocol import (
    MAX_COMMAND_LINE,
    WATCHDOG_MS_MAX,
    WATCHDOG_MS_MIN,
    Command,
    CommandRejected,
    encode_err,
    encode_ok,
    encode_ready,
    format_duty,
    parse_command,
)

FIRMWARE_VERSION = "1.0"


def _ms(t_s: float) -> int:
    """Whole milliseconds, like the sketch's millis(), so both compare time identically."""
    return round(t_s * 1000)


class BoardLogic:
    """Duties, watchdog and command handling of one valve board."""

    def __init__(
        self,
        channels: Sequence[str] = ("F1", "F2"),
        firmware: str = FIRMWARE_VERSION,
        watchdog_ms: int = 300,
    ) -> None:
        self.channels = tuple(channels)
        self.firmware = firmware
        self.default_watchdog_ms = watchdog_ms
        self.watchdog_ms = watchdog_ms
        self.watchdog = "idle"
        self._tenths = dict.fromkeys(self.channels, 0)
        self._fed_ms = 0
        self._line = bytearray()
        self._overflow = False

    def boot(self, now_s: float) -> bytes:
        """Power-on reset: every valve vented, default watchdog; returns the READY line."""
        self._tenths = dict.fromkeys(self.channels, 0)
        self.watchdog, self.watchdog_ms, self._fed_ms = "idle", self.default_watchdog_ms, _ms(now_s)
        self._line.clear()
        self._overflow = False
        return encode_ready(self.firmware, self.channels, self.watchdog_ms)

    def duties(self) -> dict[str, float]:
        """The commanded duty per channel (%)."""
        return {ch: t / 10 for ch, t in self._tenths.items()}

    def tick(self, now_s: float) -> bool:
        """Run the watchdog; True when it trips now (every valve vented, state latched)."""
        if self.watchdog != "armed" or _ms(now_s) - self._fed_ms <= self.watchdog_ms:
            return False
        self._tenths = dict.fromkeys(self.channels, 0)
        self.watchdog = "tripped"
        return True

    def feed(
        self, data: bytes, now_s: float, mangle: Callable[[bytes], bytes] | None = None
    ) -> list[tuple[bytes, bytes]]:
        """Receive bytes as the UART does; (line, reply) per completed line (``mangle``: tests)."""
        out: list[tuple[bytes, bytes]] = []
        for byte in data:
            if byte == 0x0D:  # CR is dropped wherever it is, so CRLF and LF hosts both work
                continue
            if byte != 0x0A:
                self._take(byte)
                continue
            line, overflow = bytes(self._line), self._overflow
            self._line.clear()
            self._overflow = False
            if overflow:
                out.append((line, encode_err(None, "overflow")))
            elif line:  # an empty line lets a host flush noise; it gets no reply
                line = mangle(line) if mangle else line
                out.append((line, self.handle(line, now_s)))
        return out

    def _take(self, byte: int) -> None:
        """Append a byte to the fixed line buffer, or mark the line overlong."""
        if len(self._line) < MAX_COMMAND_LINE:
            self._line.append(byte)
        else:
            self._overflow = True

    def handle(self, line: bytes, now_s: float) -> bytes:
        """The reply to one command line; every command answered OK feeds the watchdog."""
        try:
            cmd = parse_command(line)
            fields = self._apply(cmd)
        except CommandRejected as exc:
            return encode_err(exc.seq, exc.reason)
        self._fed_ms = _ms(now_s)
        return encode_ok(cmd.seq, fields)

    def _apply(self, cmd: Command) -> dict[str, str] | None:
        """Execute a parsed command; the status fields for ``S``."""
        if cmd.letter == "D":
            self._set_duty(cmd)
        elif cmd.letter == "V":
            self._tenths = dict.fromkeys(self.channels, 0)
            self.watchdog = "idle"
        elif cmd.letter == "W":
            assert cmd.watchdog_ms is not None
            if not WATCHDOG_MS_MIN <= cmd.watchdog_ms <= WATCHDOG_MS_MAX:
                raise CommandRejected("range", cmd.seq)
            self.watchdog_ms = cmd.watchdog_ms
        elif cmd.letter == "S":
            return self.status_fields()
        return None

    def _set_duty(self, cmd: Command) -> None:
        """All or nothing: a refused D leaves every duty as it was."""
        if self.watchdog == "tripped":
            raise CommandRejected("tripped", cmd.seq)
        if any(ch not in self._tenths for ch in cmd.duty_tenths):
            raise CommandRejected("channel", cmd.seq)
        if any(t > 1000 for t in cmd.duty_tenths.values()):
            raise CommandRejected("range", cmd.seq)
        self._tenths.update(cmd.duty_tenths)
        self.watchdog = "armed" if any(self._tenths.values()) else "idle"

    def status_fields(self) -> dict[str, str]:
        """The ``S`` reply's fields: duties, watchdog state and period, fw, channel names."""
        duty = ",".join(format_duty(t / 10) for t in self._tenths.values())
        return {
            "duty": duty,
            "wd": self.watchdog,
            "watchdog_ms": str(self.watchdog_ms),
            "fw": self.firmware,
            "channels": ",".join(self.channels),
        }
