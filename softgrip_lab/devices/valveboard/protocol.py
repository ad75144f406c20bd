"""The valve board's line protocol: CRC-8, framing, and the host's and the board's codecs.

Every line, in both directions, is ASCII ``BODY *CC\\n`` where ``CC`` is the CRC-8/SMBus
(poly 0x07, init 0x00) of ``BODY`` in two hex digits. ``docs/valve-board-protocol.md`` is the
reference; the firmware sketch and :mod:`softgrip_lab.testing.valveboard.board` implement the
board's side of it.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from softgrip_lab.core.errors import DeviceError

BOARD_NAME = "softgrip-valve-board"
SEQ_MODULO = 65536
MAX_COMMAND_LINE = 63  # bytes before "\n": the firmware's fixed receive buffer
MAX_REPLY_LINE = 255  # bytes before "\n" the host keeps before calling a line garbage
WATCHDOG_MS_MIN, WATCHDOG_MS_MAX = 50, 10_000
COMMANDS = "DVSHW"
WATCHDOG_STATES = ("idle", "armed", "tripped")
REASONS: dict[str, str] = {
    "crc": "the command's CRC did not match",
    "syntax": "the command is malformed",
    "range": "a value is out of range (duty 0..100 %, watchdog 50..10000 ms)",
    "channel": "unknown channel",
    "tripped": "the watchdog tripped and vented; send V to re-arm",
    "overflow": f"the line is longer than {MAX_COMMAND_LINE} bytes",
}

_CHANNEL_RE = re.compile(r"[A-Za-z][A-Za-z0-9]{0,7}")
_DUTY_RE = re.compile(r"([0-9]{1,3})(?:\.([0-9]))?")
_SEQ_RE = re.compile(r"[0-9]{1,5}")
_HEX = frozenset("0123456789abcdefABCDEF")


class ProtocolError(DeviceError):
    """A line to or from the valve board that breaks the protocol."""


class GarbageLine(ProtocolError):
    """A line with no ``*CC`` checksum: noise, boot output, not a protocol line at all."""


class CrcMismatch(ProtocolError):
    """A protocol-shaped line whose CRC does not match its body (corrupted on the wire)."""


class MalformedLine(ProtocolError):
    """A line with a valid CRC that is not a well-formed reply or READY line."""


class CommandRejected(ProtocolError):
    """The board's verdict on a bad command line: the ``ERR`` reason and the seq, if readable."""

    def __init__(self, reason: str, seq: int | None) -> None:
        self.reason = reason
        self.seq = seq
        super().__init__(f"{reason}: {REASONS.get(reason, reason)}")


def _crc_table() -> tuple[int, ...]:
    """The 256-entry table of CRC-8 with polynomial 0x07."""
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_TABLE = _crc_table()


def crc8(data: bytes) -> int:
    """CRC-8/SMBus (poly 0x07, init 0x00, no reflection, no final xor) of ``data``."""
    crc = 0
    for byte in data:
        crc = _TABLE[crc ^ byte]
    return crc


def frame(body: str) -> bytes:
    """``body`` as one wire line: ``BODY *CC\\n``."""
    raw = body.encode("ascii")
    return raw + b" *%02X\n" % crc8(raw)


def unframe(line: bytes) -> str:
    """The body of a wire line (without ``\\n``); :class:`GarbageLine` or :class:`CrcMismatch`."""
    line = line.rstrip(b"\r")
    star = line.rfind(b" *")
    tail = line[star + 2 :]
    if star < 0 or len(tail) != 2 or not all(chr(c) in _HEX for c in tail):
        raise GarbageLine(f"not a protocol line: {line[:60]!r}")
    body = line[:star]
    if crc8(body) != int(tail, 16):
        raise CrcMismatch(f"CRC mismatch: {line[:60]!r}")
    try:
        return body.decode("ascii")
    except UnicodeDecodeError as exc:  # a CRC collision on binary noise: still garbage
        raise GarbageLine(f"not ASCII: {line[:60]!r}") from exc


def next_seq(seq: int) -> int:
    """The sequence number after ``seq`` (wraps at 65536)."""
    return (seq + 1) % SEQ_MODULO


def format_duty(duty_pct: float) -> str:
    """A duty (%) as the wire writes it: one decimal."""
    return f"{duty_pct:.1f}"


# --- the host's side: commands out, replies and READY lines in ------------------------------


def encode_command(letter: str, seq: int, args: Sequence[str] = ()) -> bytes:
    """One command line, e.g. ``encode_command("V", 3)`` -> ``b"V 3 *.."``."""
    return frame(" ".join([letter, str(seq), *args]))


def encode_duty(seq: int, duty_pct: Mapping[str, float]) -> bytes:
    """A ``D`` command setting each given channel's duty (already in 0..100 %)."""
    return encode_command("D", seq, [f"{ch}={format_duty(d)}" for ch, d in duty_pct.items()])


@dataclass(frozen=True)
class Reply:
    """A board reply: ``OK`` (with its key=value fields) or ``ERR`` (with its reason)."""

    ok: bool
    seq: int | None
    reason: str = ""
    fields: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Ready:
    """The board's boot line: firmware version, channel names and default watchdog."""

    firmware: str
    channels: tuple[str, ...]
    watchdog_ms: int


@dataclass(frozen=True)
class Status:
    """A parsed status reply: duty per channel (%, board order), watchdog state and period, fw."""

    duty: dict[str, float]
    watchdog: str
    watchdog_ms: int
    firmware: str


def _fields(tokens: Sequence[str], what: str) -> dict[str, str]:
    """``key=value`` tokens as a dict; :class:`MalformedLine` on anything else."""
    out: dict[str, str] = {}
    for tok in tokens:
        key, eq, value = tok.partition("=")
        if not eq or not key:
            raise MalformedLine(f"{what}: expected key=value, got {tok!r}")
        out[key] = value
    return out


def _seq(text: str) -> int | None:
    """A seq token as an int, None when it is not a valid seq."""
    if not _SEQ_RE.fullmatch(text) or int(text) >= SEQ_MODULO:
        return None
    return int(text)


def parse_reply(body: str) -> Reply:
    """An ``OK``/``ERR`` reply body; :class:`MalformedLine` when it is neither."""
    tokens = body.split(" ")
    seq = _seq(tokens[1]) if len(tokens) > 1 else None
    if tokens[0] == "OK" and seq is not None:
        return Reply(True, seq, fields=_fields(tokens[2:], "OK reply"))
    if tokens[0] == "ERR" and len(tokens) == 3 and (seq is not None or tokens[1] == "-"):
        return Reply(False, seq, reason=tokens[2])
    raise MalformedLine(f"not a reply: {body!r}")


def parse_ready(body: str) -> Ready:
    """A READY line body; :class:`MalformedLine` when it is not one."""
    tokens = body.split(" ")
    if len(tokens) < 3 or tokens[0] != "READY" or tokens[1] != BOARD_NAME:
        raise MalformedLine(f"not a READY line: {body!r}")
    fields = _fields(tokens[3:], "READY line")
    channels = tuple(fields.get("channels", "").split(","))
    wd = fields.get("watchdog_ms", "")
    if not all(_CHANNEL_RE.fullmatch(c) for c in channels) or not wd.isdigit():
        raise MalformedLine(f"READY line without channels/watchdog_ms: {body!r}")
    return Ready(tokens[2], channels, int(wd))


def find_ready(line: bytes) -> Ready | None:
    """The READY line inside ``line`` (boot noise may precede it on the same line), else None."""
    start = line.rfind(b"READY ")
    if start < 0:
        return None
    try:
        return parse_ready(unframe(line[start:]))
    except ProtocolError:
        return None


def parse_status(reply: Reply) -> Status:
    """The fields of an ``S`` reply; :class:`MalformedLine` when they do not add up."""
    f = reply.fields
    try:
        duties = [float(x) for x in f["duty"].split(",")]
        channels = f["channels"].split(",")
        status = Status(
            dict(zip(channels, duties, strict=True)), f["wd"], int(f["watchdog_ms"]), f["fw"]
        )
    except (KeyError, ValueError) as exc:
        raise MalformedLine(f"bad status reply {f!r}: {exc}") from exc
    if status.watchdog not in WATCHDOG_STATES or len(status.duty) != len(channels):
        raise MalformedLine(f"bad status reply {f!r}")
    return status


# --- the board's side: commands in, replies out (the sketch does the same in C++) ------------


@dataclass(frozen=True)
class Command:
    """A valid command: its letter, seq and arguments (``D``: channel -> tenths of a percent)."""

    letter: str
    seq: int
    duty_tenths: dict[str, int] = field(default_factory=dict)
    watchdog_ms: int | None = None


def _args(letter: str, seq: int, args: Sequence[str]) -> Command:
    """Check a command's arguments (syntax only; channels and ranges are the board's business)."""
    if letter in "VSH":
        if args:
            raise CommandRejected("syntax", seq)
        return Command(letter, seq)
    pairs = [a.partition("=") for a in args]
    if not pairs or any(not eq or not k for k, eq, _ in pairs):
        raise CommandRejected("syntax", seq)
    if letter == "W":
        if len(pairs) != 1 or pairs[0][0] != "ms" or not _SEQ_RE.fullmatch(pairs[0][2]):
            raise CommandRejected("syntax", seq)
        return Command(letter, seq, watchdog_ms=int(pairs[0][2]))
    duties: dict[str, int] = {}
    for key, _, value in pairs:
        m = _DUTY_RE.fullmatch(value)
        if m is None or key in duties:
            raise CommandRejected("syntax", seq)
        duties[key] = int(m.group(1)) * 10 + int(m.group(2) or 0)
    return Command(letter, seq, duty_tenths=duties)


def parse_command(line: bytes) -> Command:
    """A received command line (no ``\\n``); :class:`CommandRejected` with the ERR reason."""
    line = line.replace(b"\r", b"")  # the firmware drops every CR, wherever it is
    parts = line.split(b" ")
    seq = _seq(parts[1].decode("ascii", "replace")) if len(parts) > 1 else None
    if len(line) > MAX_COMMAND_LINE:
        raise CommandRejected("overflow", None)
    try:
        body = unframe(line)
    except CrcMismatch:
        raise CommandRejected("crc", seq) from None
    except GarbageLine:
        raise CommandRejected("syntax", seq) from None
    tokens = body.split(" ")
    if len(tokens) < 2 or tokens[0] not in COMMANDS or len(tokens[0]) != 1 or seq is None:
        raise CommandRejected("syntax", seq)
    return _args(tokens[0], seq, tokens[2:])


def encode_ok(seq: int, fields: Mapping[str, str] | None = None) -> bytes:
    """An ``OK`` reply line with optional ``key=value`` fields."""
    extra = [f"{k}={v}" for k, v in (fields or {}).items()]
    return frame(" ".join(["OK", str(seq), *extra]))


def encode_err(seq: int | None, reason: str) -> bytes:
    """An ``ERR`` reply line; ``-`` stands for a seq the board could not read."""
    return frame(f"ERR {'-' if seq is None else seq} {reason}")


def encode_ready(firmware: str, channels: Sequence[str], watchdog_ms: int) -> bytes:
    """The boot line, preceded by CR LF so boot noise without a newline cannot prefix it."""
    ch = ",".join(channels)
    return b"\r\n" + frame(f"READY {BOARD_NAME} {firmware} channels={ch} watchdog_ms={watchdog_ms}")
