"""Pure encode/decode of every ATI F/T frame and packet the load-cell drivers and emulators use.

Layouts (see ``docs/load-cell.md`` for where each was checked):

* Net F/T RDT over UDP: request ``>HHI`` (header 0x1234, command, sample count), record
  ``>III6i`` (RDT sequence, F/T sequence, status, Fx, Fy, Fz, Tx, Ty, Tz), big-endian.
* Net F/T CAN port: a 1-byte command to the base ID; short data come back little-endian as
  ``<hhhh`` Fx, Tx, Fy, Ty on base+5 and ``<hhHH`` Fz, Tz, status, sample number on base+6.
* NETCANOEM board: ID = base << 4 | opcode, big-endian payloads: opcode 0 ``>Hhhh`` (status, SG0,
  SG2, SG4), opcode 1 ``>hhh`` (SG1, SG3, SG5), opcodes 2-4 ``>ff`` (two calibration-matrix
  elements of the requested row), opcode 7 ``>II`` (counts per force, counts per torque).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

Six = tuple[float, float, float, float, float, float]
Counts6 = tuple[int, int, int, int, int, int]


class CodecError(ValueError):
    """A frame or packet that does not have the layout its ID or port promises."""


# --- Net F/T RDT (UDP) ------------------------------------------------------------------------

RDT_PORT = 49152
RDT_HEADER = 0x1234
RDT_STOP = 0x0000
RDT_START = 0x0002
RDT_BIAS = 0x0042
RDT_INFINITE = 0
_RDT_REQUEST = struct.Struct(">HHI")
_RDT_RECORD = struct.Struct(">III6i")
RDT_REQUEST_SIZE = _RDT_REQUEST.size  # 8
RDT_RECORD_SIZE = _RDT_RECORD.size  # 36


@dataclass(frozen=True, slots=True)
class RdtRecord:
    """One RDT record: sequence numbers, the 32-bit status word and the six axes in counts."""

    rdt_sequence: int
    ft_sequence: int
    status: int
    counts: Counts6


def encode_rdt_request(command: int, sample_count: int = RDT_INFINITE) -> bytes:
    """The 8-byte RDT request for ``command`` (0 samples = stream until stopped)."""
    return _RDT_REQUEST.pack(RDT_HEADER, command, sample_count)


def decode_rdt_request(data: bytes) -> tuple[int, int]:
    """``(command, sample_count)`` of an RDT request; raises :class:`CodecError` if malformed."""
    if len(data) != RDT_REQUEST_SIZE:
        raise CodecError(f"RDT request of {len(data)} bytes (expected {RDT_REQUEST_SIZE})")
    header, command, count = _RDT_REQUEST.unpack(data)
    if header != RDT_HEADER:
        raise CodecError(f"RDT request header 0x{header:04x} (expected 0x{RDT_HEADER:04x})")
    return command, count


def encode_rdt_record(record: RdtRecord) -> bytes:
    """The 36-byte RDT record."""
    return _RDT_RECORD.pack(record.rdt_sequence, record.ft_sequence, record.status, *record.counts)


def decode_rdt_record(data: bytes) -> RdtRecord:
    """An RDT record; raises :class:`CodecError` unless ``data`` is exactly 36 bytes."""
    if len(data) != RDT_RECORD_SIZE:
        raise CodecError(f"RDT packet of {len(data)} bytes (expected {RDT_RECORD_SIZE})")
    rdt_seq, ft_seq, status, *counts = _RDT_RECORD.unpack(data)
    return RdtRecord(rdt_seq, ft_seq, status, tuple(counts))  # type: ignore[arg-type]


def scale_counts(counts: Sequence[float], counts_per_force: float, counts_per_torque: float) -> Six:
    """Counts (Fx, Fy, Fz, Tx, Ty, Tz) to N and N m."""
    f, t = counts_per_force, counts_per_torque
    return (
        counts[0] / f,
        counts[1] / f,
        counts[2] / f,
        counts[3] / t,
        counts[4] / t,
        counts[5] / t,
    )


def to_counts(
    values: Sequence[float], counts_per_force: float, counts_per_torque: float
) -> Counts6:
    """N and N m to rounded counts (the inverse of :func:`scale_counts`; emulators use it)."""
    f, t = counts_per_force, counts_per_torque
    scales = (f, f, f, t, t, t)
    return tuple(round(v * s) for v, s in zip(values, scales, strict=True))  # type: ignore[return-value]


# --- Net F/T CAN port -------------------------------------------------------------------------

NETFT_CAN_REQUEST_SHORT = 0x02
NETFT_CAN_BIAS = 0x04
NETFT_CAN_SHORT_A = 5  # offset from the base ID: Fx, Tx, Fy, Ty
NETFT_CAN_SHORT_B = 6  # offset from the base ID: Fz, Tz, status, sample number
_NETFT_A = struct.Struct("<hhhh")
_NETFT_B = struct.Struct("<hhHH")
_INT16 = (-32768, 32767)


@dataclass(frozen=True, slots=True)
class NetFtShortB:
    """The second short-data frame: Fz, Tz (counts), the status word and the sample number."""

    fz: int
    tz: int
    status: int
    sample: int


def encode_netft_can_command(command: int) -> bytes:
    """The 1-byte payload of a Net F/T CAN command (request short data, bias)."""
    return bytes([command])


def _check_len(data: bytes, size: int, what: str) -> None:
    if len(data) != size:
        raise CodecError(f"{what}: {len(data)} data bytes (expected {size})")


def decode_netft_short_a(data: bytes) -> tuple[int, int, int, int]:
    """``(Fx, Tx, Fy, Ty)`` counts of the base+5 frame."""
    _check_len(data, _NETFT_A.size, "Net F/T short data (base+5)")
    return _NETFT_A.unpack(data)  # type: ignore[return-value]


def decode_netft_short_b(data: bytes) -> NetFtShortB:
    """Fz, Tz, status and sample number of the base+6 frame."""
    _check_len(data, _NETFT_B.size, "Net F/T short data (base+6)")
    return NetFtShortB(*_NETFT_B.unpack(data))


def netft_short_counts(a: tuple[int, int, int, int], b: NetFtShortB) -> Counts6:
    """The six axes (Fx, Fy, Fz, Tx, Ty, Tz) from a base+5 / base+6 pair."""
    fx, tx, fy, ty = a
    return (fx, fy, b.fz, tx, ty, b.tz)


def _clamp16(value: int) -> int:
    # the short format saturates rather than wraps: an emulated overload must look like one
    return max(_INT16[0], min(_INT16[1], value))


def encode_netft_short(counts: Counts6, status: int, sample: int) -> tuple[bytes, bytes]:
    """The base+5 and base+6 payloads for six axes in counts (clamped to int16)."""
    fx, fy, fz, tx, ty, tz = (_clamp16(c) for c in counts)
    a = _NETFT_A.pack(fx, tx, fy, ty)
    b = _NETFT_B.pack(fz, tz, status & 0xFFFF, sample & 0xFFFF)
    return a, b


# --- NETCANOEM board --------------------------------------------------------------------------

OEM_READ_SG = 0x0  # request: no data; answers on opcodes 0 and 1
OEM_SG_B = 0x1
OEM_READ_MATRIX = 0x2  # request: 1 byte (row = axis 0..5); answers on opcodes 2, 3, 4
OEM_SET_CALIBRATION = 0x6  # request: 1 byte (index 0..15); answer echoes the index
OEM_READ_COUNTS = 0x7  # request: no data; answer: counts per force, counts per torque
OEM_MAX_BASE = 0x7F
_OEM_SG_A = struct.Struct(">Hhhh")
_OEM_SG_B = struct.Struct(">hhh")
_OEM_PAIR = struct.Struct(">ff")
_OEM_COUNTS = struct.Struct(">II")


def oem_id(base: int, opcode: int) -> int:
    """The 11-bit CAN ID of ``opcode`` on the board at ``base`` (7 bits)."""
    return ((base & OEM_MAX_BASE) << 4) | (opcode & 0xF)


def oem_split_id(arbitration_id: int) -> tuple[int, int]:
    """``(base, opcode)`` of a NETCANOEM CAN ID."""
    return (arbitration_id >> 4) & OEM_MAX_BASE, arbitration_id & 0xF


def decode_oem_sg_a(data: bytes) -> tuple[int, int, int, int]:
    """``(status, SG0, SG2, SG4)`` of an opcode-0 answer."""
    _check_len(data, _OEM_SG_A.size, "NETCANOEM gauges (opcode 0)")
    return _OEM_SG_A.unpack(data)  # type: ignore[return-value]


def decode_oem_sg_b(data: bytes) -> tuple[int, int, int]:
    """``(SG1, SG3, SG5)`` of an opcode-1 answer."""
    _check_len(data, _OEM_SG_B.size, "NETCANOEM gauges (opcode 1)")
    return _OEM_SG_B.unpack(data)  # type: ignore[return-value]


def oem_gauges(a: tuple[int, int, int, int], b: tuple[int, int, int]) -> Counts6:
    """SG0..SG5 in order from an opcode-0 / opcode-1 pair (the board interleaves them)."""
    _, sg0, sg2, sg4 = a
    sg1, sg3, sg5 = b
    return (sg0, sg1, sg2, sg3, sg4, sg5)


def encode_oem_gauges(status: int, gauges: Sequence[int]) -> tuple[bytes, bytes]:
    """The opcode-0 and opcode-1 payloads for SG0..SG5 (clamped to int16)."""
    g = [_clamp16(int(v)) for v in gauges]
    return _OEM_SG_A.pack(status & 0xFFFF, g[0], g[2], g[4]), _OEM_SG_B.pack(g[1], g[3], g[5])


def decode_oem_pair(data: bytes) -> tuple[float, float]:
    """Two calibration-matrix elements (big-endian float32) of an opcode 2, 3 or 4 answer."""
    _check_len(data, _OEM_PAIR.size, "NETCANOEM matrix row part")
    return _OEM_PAIR.unpack(data)  # type: ignore[return-value]


def encode_oem_row(row: Sequence[float]) -> tuple[bytes, bytes, bytes]:
    """The opcode 2, 3 and 4 payloads of one matrix row (six floats)."""
    return (
        _OEM_PAIR.pack(row[0], row[1]),
        _OEM_PAIR.pack(row[2], row[3]),
        _OEM_PAIR.pack(row[4], row[5]),
    )


def decode_oem_counts(data: bytes) -> tuple[int, int]:
    """``(counts per force, counts per torque)`` of an opcode-7 answer."""
    _check_len(data, _OEM_COUNTS.size, "NETCANOEM counts per unit (opcode 7)")
    return _OEM_COUNTS.unpack(data)  # type: ignore[return-value]


def encode_oem_counts(counts_per_force: int, counts_per_torque: int) -> bytes:
    """The opcode-7 payload."""
    return _OEM_COUNTS.pack(counts_per_force, counts_per_torque)


def oem_wrench(
    matrix: Sequence[Sequence[float]],
    gauges: Sequence[float],
    counts_per_force: float,
    counts_per_torque: float,
) -> Six:
    """Fx..Tz = (M . gauges) / counts per unit; ``gauges`` already biased."""
    counts = [sum(m * g for m, g in zip(row, gauges, strict=True)) for row in matrix]
    return scale_counts(counts, counts_per_force, counts_per_torque)


# --- status words -----------------------------------------------------------------------------

OEM_STATUS_BITS: dict[int, str] = {
    0: "watchdog reset",
    1: "DAC/ADC check too high",
    2: "DAC/ADC check too low",
    3: "artificial ground out of range",
    4: "supply voltage too high",
    5: "supply voltage too low",
    6: "bad active calibration",
    7: "EEPROM failure",
    8: "invalid configuration",
    11: "sensor temperature too high",
    12: "sensor temperature too low",
    14: "CAN bus error",
    15: "any error",
}


def _bits(status: int) -> list[int]:
    return [b for b in range(32) if status >> b & 1]


def describe_oem_status(status: int) -> str:
    """The NETCANOEM status word's set bits in words."""
    return ", ".join(OEM_STATUS_BITS.get(b, f"bit {b} (reserved)") for b in _bits(status))


def describe_netft_status(status: int) -> str:
    """The Net F/T system status word's set bits (the manual's "System Status Code" names them)."""
    names = ", ".join(str(b) for b in reversed(_bits(status)))
    return f"Net F/T system status bits {names} set (non-zero: the system needs attention)"
