"""Emulated ATI CAN boards for tests and rehearsals: the Net F/T CAN port and the NETCANOEM.

Each emulator answers on a python-can bus the caller opens (in tests a ``virtual`` bus on the
channel the driver uses), in a daemon thread. Forces come from ``wrench_source()`` (N, N m), so
the simulated rig can drive them. Fault injection: ``silent`` (ignore requests, answer nothing),
``status`` (the status word sent), ``extra_load`` (N, N m added to the source: an overload),
``send_error_frame()``, ``short_frame_next()`` (the next answer's first frame is one byte short).
Give each emulator a bus of its own: two threads reading one python-can bus object split its
frames between them.
"""

from __future__ import annotations

import struct
import threading
from collections.abc import Callable, Sequence
from typing import Self

import can
import numpy as np

from softgrip_lab.devices.loadcell import codec
from softgrip_lab.devices.loadcell.codec import Six

WrenchSource = Callable[[], Sequence[float]]


def _zero() -> Six:
    return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _frame(arbitration_id: int, data: bytes) -> can.Message:
    return can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False)


class _CanEmulator:
    """The request loop shared by both boards."""

    def __init__(self, bus: can.BusABC, wrench_source: WrenchSource | None) -> None:
        self.bus = bus
        self.wrench_source = wrench_source or _zero
        self.silent = False
        self.status = 0
        self.extra_load: Six = _zero()
        self.requests: list[tuple[int, bytes]] = []
        self._short_next = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=type(self).__name__, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.bus.recv(timeout=0.02)
            except can.CanOperationError:
                return  # the caller shut the bus down first
            if msg is None or msg.is_error_frame:
                continue
            self.requests.append((msg.arbitration_id, bytes(msg.data)))
            if not self.silent:
                self._answer(msg)

    def _answer(self, msg: can.Message) -> None:
        raise NotImplementedError

    def load(self) -> list[float]:
        """What the sensor feels (N, N m): the source plus any injected extra load."""
        return [w + e for w, e in zip(self.wrench_source(), self.extra_load, strict=True)]

    def _send(self, arbitration_id: int, data: bytes, first: bool = False) -> None:
        if first and self._short_next:
            self._short_next, data = False, data[:-1]
        self.bus.send(_frame(arbitration_id, data))

    def send_error_frame(self) -> None:
        """Put one CAN error frame on the bus (as a controller reports a bit or CRC error)."""
        self.bus.send(
            can.Message(
                is_error_frame=True,
                arbitration_id=0x20000004,
                data=bytes([0, 0x08, 0, 0, 0, 0, 0, 0]),
                is_extended_id=True,
            )
        )

    def short_frame_next(self) -> None:
        """Make the next answer's first frame one byte short (a corrupt frame)."""
        self._short_next = True

    def close(self) -> None:
        """Stop answering (the bus stays open: the caller owns it)."""
        self._stop.set()
        self._thread.join(timeout=2.0)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class NetFTCanEmulator(_CanEmulator):
    """A Net F/T CAN port: answers 0x02 with short data, applies 0x04 (bias) to later data."""

    def __init__(
        self,
        bus: can.BusABC,
        base_id: int = 0x100,
        counts_per_force: float = 1000.0,
        counts_per_torque: float = 1000.0,
        wrench_source: WrenchSource | None = None,
    ) -> None:
        self.base_id = base_id
        self.scale = (counts_per_force, counts_per_torque)
        self.bias_counts = (0, 0, 0, 0, 0, 0)
        self.sample = 0
        super().__init__(bus, wrench_source)

    def counts(self) -> codec.Counts6:
        """The present load in counts, less the bias."""
        raw = codec.to_counts(self.load(), *self.scale)
        return tuple(r - b for r, b in zip(raw, self.bias_counts, strict=True))  # type: ignore[return-value]

    def _answer(self, msg: can.Message) -> None:
        if msg.arbitration_id != self.base_id or len(msg.data) != 1:
            return
        if msg.data[0] == codec.NETFT_CAN_BIAS:
            self.bias_counts = codec.to_counts(self.load(), *self.scale)
        elif msg.data[0] == codec.NETFT_CAN_REQUEST_SHORT:
            self.sample = (self.sample + 1) & 0xFFFF
            a, b = codec.encode_netft_short(self.counts(), self.status, self.sample)
            self._send(self.base_id + codec.NETFT_CAN_SHORT_A, a, first=True)
            self._send(self.base_id + codec.NETFT_CAN_SHORT_B, b)


def _f32(matrix: Sequence[Sequence[float]]) -> np.ndarray:
    """The matrix as the board sends it (float32), so driver and emulator agree exactly."""
    return np.array(matrix, dtype=np.float32).astype(np.float64)


DEFAULT_MATRIX = [
    [0.9, 0.1, 0.0, 0.0, 0.05, 0.0],
    [0.0, 1.1, 0.1, 0.0, 0.0, 0.0],
    [0.1, 0.0, 1.0, 0.05, 0.0, 0.0],
    [0.0, 0.0, 0.0, 1.2, 0.1, 0.0],
    [0.0, 0.05, 0.0, 0.0, 0.8, 0.1],
    [0.0, 0.0, 0.1, 0.0, 0.0, 1.0],
]


class NetCanOemEmulator(_CanEmulator):
    """A NETCANOEM board: a calibration matrix, counts per unit, and raw gauges with an offset."""

    def __init__(
        self,
        bus: can.BusABC,
        base_id: int = 0x0A,
        matrix: Sequence[Sequence[float]] = DEFAULT_MATRIX,
        counts_per_force: int = 1000,
        counts_per_torque: int = 1000,
        gauge_offset: Sequence[int] = (120, -80, 40, 300, -150, 60),
        wrench_source: WrenchSource | None = None,
    ) -> None:
        self.base_id = base_id
        self.matrix = _f32(matrix)
        self.counts_per_unit = (counts_per_force, counts_per_torque)
        self.gauge_offset = np.array(gauge_offset, dtype=np.float64)
        self.calibration = 0
        super().__init__(bus, wrench_source)

    def gauges(self) -> list[int]:
        """Raw gauges whose calibrated, offset-free wrench is ``wrench_source()``."""
        f, t = self.counts_per_unit
        counts = np.array(self.load(), dtype=np.float64) * np.array([f, f, f, t, t, t])
        return [round(g) for g in np.linalg.solve(self.matrix, counts) + self.gauge_offset]

    def _answer(self, msg: can.Message) -> None:
        base, opcode = codec.oem_split_id(msg.arbitration_id)
        if base != self.base_id:
            return
        if opcode == codec.OEM_READ_SG and not msg.data:
            a, b = codec.encode_oem_gauges(self.status, self.gauges())
            self._send(codec.oem_id(base, codec.OEM_READ_SG), a, first=True)
            self._send(codec.oem_id(base, codec.OEM_SG_B), b)
        elif opcode == codec.OEM_READ_MATRIX and len(msg.data) == 1 and msg.data[0] < 6:
            for op, part in zip(
                (2, 3, 4), codec.encode_oem_row(self.matrix[msg.data[0]]), strict=True
            ):
                self._send(codec.oem_id(base, op), part)
        elif opcode == codec.OEM_READ_COUNTS:
            self._send(codec.oem_id(base, opcode), codec.encode_oem_counts(*self.counts_per_unit))
        elif opcode == codec.OEM_SET_CALIBRATION and len(msg.data) == 1:
            self.calibration = msg.data[0]
            self._send(codec.oem_id(base, opcode), struct.pack(">B", self.calibration))
