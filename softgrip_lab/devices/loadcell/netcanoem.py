"""The ATI NETCANOEM transducer board on CAN: raw gauges, calibration read from the board.

At start the driver (optionally) selects a calibration (opcode 6), reads the 6x6 calibration
matrix row by row (opcode 2 with the row; answers on opcodes 2, 3, 4) and the counts per unit
(opcode 7). While streaming it polls opcode 0; the board answers SG0, SG2, SG4 with the status
word on opcode 0 and SG1, SG3, SG5 on opcode 1, big-endian. The board has no bias command:
the wrench is ``M . gauges / counts`` and ``bias()`` subtracts an average taken on the host.
"""

from __future__ import annotations

from typing import Any

import can

from softgrip_lab.core.errors import ConfigError, DeviceError
from softgrip_lab.devices.loadcell.canlink import PolledCanLoadCell, frame
from softgrip_lab.devices.loadcell.codec import (
    OEM_MAX_BASE,
    OEM_READ_COUNTS,
    OEM_READ_MATRIX,
    OEM_READ_SG,
    OEM_SET_CALIBRATION,
    OEM_SG_B,
    CodecError,
    decode_oem_counts,
    decode_oem_pair,
    decode_oem_sg_a,
    decode_oem_sg_b,
    describe_oem_status,
    oem_gauges,
    oem_id,
    oem_wrench,
)

_QUERY_TIMEOUT_S = 0.1


class NetCanOem(PolledCanLoadCell):
    """ATI NETCANOEM board over python-can, polled at ``rate_hz``, biased on the host."""

    def __init__(
        self,
        channel: str,
        interface: str = "socketcan",
        bitrate: int = 1_000_000,
        *,
        base_id: int,
        calibration: int | None = None,
        rate_hz: float = 500.0,
        startup_timeout_s: float = 1.0,
        **base: Any,
    ) -> None:
        if not 0 <= base_id <= OEM_MAX_BASE:
            raise ConfigError(f"load cell: NETCANOEM base_id 0x{base_id:x} is not 7 bits (0..0x7f)")
        if calibration is not None and not 0 <= calibration <= 15:
            raise ConfigError(f"load cell: NETCANOEM calibration {calibration} is not 0..15")
        super().__init__(
            channel,
            interface,
            bitrate,
            rate_hz,
            status_width=4,
            describe_status=describe_oem_status,
            **base,
        )
        self.base_id = base_id
        self.source = f"the NETCANOEM at base 0x{base_id:02x} on {self.channel}"
        self._pending: tuple[int, int, int, int] | None = None
        try:
            self._configure(calibration)
        except DeviceError:
            self.close()
            raise
        self._start(f"netcanoem-{channel}")
        if not self.wait_for_data(startup_timeout_s):
            self.close()
            raise DeviceError(
                f"load cell: no gauge data from the NETCANOEM at base 0x{base_id:02x} "
                f"on {self.channel} within {startup_timeout_s:g} s"
            )

    def _id(self, opcode: int) -> int:
        return oem_id(self.base_id, opcode)

    def _ask(self, opcode: int, data: bytes, answers: tuple[int, ...], what: str) -> list[bytes]:
        """The payloads answering ``opcode``, in ``answers`` order, or a DeviceError."""
        ids = [self._id(op) for op in answers]
        got = self.query(frame(self._id(opcode), data), set(ids), _QUERY_TIMEOUT_S)
        if len(got) != len(ids):
            raise DeviceError(
                f"load cell: NETCANOEM at base 0x{self.base_id:02x} on {self.channel} "
                f"did not answer {what} (opcode {opcode}) within "
                f"{_QUERY_TIMEOUT_S * 1e3:.0f} ms"
            )
        return [got[i] for i in ids]

    def _configure(self, calibration: int | None) -> None:
        """Select the calibration, then read its matrix and counts per unit."""
        try:
            if calibration is not None:
                (echo,) = self._ask(
                    OEM_SET_CALIBRATION,
                    bytes([calibration]),
                    (OEM_SET_CALIBRATION,),
                    "set calibration",
                )
                if echo[:1] != bytes([calibration]):
                    raise DeviceError(f"load cell: NETCANOEM refused calibration {calibration}")
            self.matrix = [self._read_row(row) for row in range(6)]
            (counts,) = self._ask(OEM_READ_COUNTS, b"", (OEM_READ_COUNTS,), "counts per unit")
            self.counts_per_force, self.counts_per_torque = decode_oem_counts(counts)
        except CodecError as exc:
            raise DeviceError(f"load cell: NETCANOEM calibration data malformed: {exc}") from exc
        if not (self.counts_per_force and self.counts_per_torque):
            raise DeviceError("load cell: NETCANOEM reports zero counts per unit")

    def _read_row(self, row: int) -> list[float]:
        parts = self._ask(OEM_READ_MATRIX, bytes([row]), (2, 3, 4), f"matrix row {row}")
        return [v for part in parts for v in decode_oem_pair(part)]

    def _request(self) -> can.Message:
        return frame(self._id(OEM_READ_SG), b"")

    def _on_frame(self, msg: can.Message) -> None:
        opcode = msg.arbitration_id - self._id(0)
        if opcode not in (OEM_READ_SG, OEM_SG_B):
            return  # other boards, other traffic
        if opcode == OEM_READ_SG and not msg.data:
            return  # a gauge request (ours echoed, or another host polling the board)
        try:
            if opcode == OEM_READ_SG:
                self._pending = decode_oem_sg_a(bytes(msg.data))
                return
            b = decode_oem_sg_b(bytes(msg.data))
        except CodecError as exc:
            self._pending = None
            self._reject(str(exc))
            return
        if self._pending is None:
            self._reject("NETCANOEM gauges: opcode 1 frame without its opcode 0 frame")
            return
        status = self._pending[0]
        gauges = oem_gauges(self._pending, b)
        self._pending = None
        self._publish(
            oem_wrench(self.matrix, gauges, self.counts_per_force, self.counts_per_torque), status
        )
