"""The Net F/T box's CAN port: poll with "request short data", bias with the device command.

Every period the reader sends the 1-byte command 0x02 to the base ID; the box answers with two
frames, base+5 (Fx, Tx, Fy, Ty) and base+6 (Fz, Tz, status, sample number), int16 little-endian
counts. A base+6 frame is only used after its base+5 partner (a new request ends an ongoing
transmission, so an orphan half is possible and is rejected).
"""

from __future__ import annotations

from typing import Any

import can

from softgrip_lab.core.errors import ConfigError, DeviceError
from softgrip_lab.devices.loadcell.canlink import PolledCanLoadCell, frame
from softgrip_lab.devices.loadcell.codec import (
    NETFT_CAN_BIAS,
    NETFT_CAN_REQUEST_SHORT,
    NETFT_CAN_SHORT_A,
    NETFT_CAN_SHORT_B,
    CodecError,
    decode_netft_short_a,
    decode_netft_short_b,
    describe_netft_status,
    encode_netft_can_command,
    netft_short_counts,
    scale_counts,
)


class NetFTCan(PolledCanLoadCell):
    """ATI Net F/T over its CAN port (python-can), polled at ``rate_hz``."""

    def __init__(
        self,
        channel: str,
        interface: str = "socketcan",
        bitrate: int = 1_000_000,
        *,
        base_id: int,
        counts_per_force: float,
        counts_per_torque: float,
        rate_hz: float = 500.0,
        startup_timeout_s: float = 1.0,
        **base: Any,
    ) -> None:
        if not 0 <= base_id <= 0x7FF - NETFT_CAN_SHORT_B:
            raise ConfigError(
                f"load cell: base_id 0x{base_id:x} leaves no room for base+6 in an 11-bit CAN ID"
            )
        super().__init__(
            channel,
            interface,
            bitrate,
            rate_hz,
            status_width=4,
            describe_status=describe_netft_status,
            **base,
        )
        self.base_id = base_id
        self.source = f"the Net F/T at CAN base ID 0x{base_id:03x} on {self.channel}"
        self._scale = (counts_per_force, counts_per_torque)
        self._pending: tuple[int, int, int, int] | None = None
        self._start(f"netft-can-{channel}")
        if not self.wait_for_data(startup_timeout_s):
            self.close()
            raise DeviceError(
                f"load cell: no short data from the Net F/T at CAN base ID "
                f"0x{base_id:03x} on {self.channel} within {startup_timeout_s:g} s"
            )

    def _request(self) -> can.Message:
        return frame(self.base_id, encode_netft_can_command(NETFT_CAN_REQUEST_SHORT))

    def _on_frame(self, msg: can.Message) -> None:
        offset = msg.arbitration_id - self.base_id
        if offset not in (NETFT_CAN_SHORT_A, NETFT_CAN_SHORT_B):
            return  # other traffic on the bus (or our own requests echoed)
        try:
            if offset == NETFT_CAN_SHORT_A:
                self._pending = decode_netft_short_a(bytes(msg.data))
                return
            b = decode_netft_short_b(bytes(msg.data))
        except CodecError as exc:
            self._pending = None
            self._reject(str(exc))
            return
        if self._pending is None:
            self._reject("Net F/T short data: base+6 frame without its base+5 frame")
            return
        counts = netft_short_counts(self._pending, b)
        self._pending = None
        self._publish(scale_counts(counts, *self._scale), b.status)

    def bias(self, n_samples: int = 32, timeout_s: float = 1.0) -> None:
        """Send the bias command (0x04) and let it settle (the box does not acknowledge it)."""
        if not self._send(frame(self.base_id, encode_netft_can_command(NETFT_CAN_BIAS))):
            raise DeviceError(f"load cell: bias command not sent: {self._link_error}")
        self._settle("bias", timeout_s)
