"""The Net F/T box over Ethernet: the RDT protocol on UDP port 49152.

The driver sends "start streaming" (0x0002) with sample count 0 (until stopped) and the box
streams 36-byte records at its configured RDT rate. The reader receives with a short socket
timeout so it notices ``close()``; packets of the wrong length or out of sequence are rejected
and counted. ``bias()`` sends 0x0042; ``close()`` sends 0x0000. Socket errors are converted here.
"""

from __future__ import annotations

import socket
from typing import Any

from softgrip_lab.core.errors import DeviceError
from softgrip_lab.devices.loadcell.codec import (
    RDT_BIAS,
    RDT_INFINITE,
    RDT_PORT,
    RDT_START,
    RDT_STOP,
    CodecError,
    decode_rdt_record,
    encode_rdt_request,
    scale_counts,
)
from softgrip_lab.devices.loadcell.streaming import StreamingLoadCell

_RECV_BYTES = 512  # larger than a record, so an over-long packet shows its true length
_RESEND_S = 0.1  # UDP may lose the start command: repeat it until data arrive


class NetFTUdp(StreamingLoadCell):
    """ATI Net F/T streaming RDT records over UDP."""

    def __init__(
        self,
        host: str,
        port: int = RDT_PORT,
        *,
        counts_per_force: float,
        counts_per_torque: float,
        recv_timeout_s: float = 0.02,
        startup_timeout_s: float = 1.0,
        **base: Any,
    ) -> None:
        super().__init__(status_width=8, **base)
        self.address = f"{host}:{port}"
        self.source = f"the Net F/T at {self.address}"
        self._scale = (counts_per_force, counts_per_torque)
        self._last_seq: int | None = None
        self._sock = self._connect(host, port, recv_timeout_s)
        self._start(f"netft-udp-{self.address}")
        if not self._start_streaming(startup_timeout_s):
            self.close()
            raise DeviceError(
                f"load cell: no RDT data from the Net F/T at {self.address} "
                f"within {startup_timeout_s:g} s{self._why()}"
            )

    def _connect(self, host: str, port: int, timeout_s: float) -> socket.socket:
        """A UDP socket connected to the box (so only its datagrams are received)."""
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.settimeout(timeout_s)
            sock.connect((host, port))
        except OSError as exc:
            sock.close()
            raise DeviceError(
                f"load cell: cannot reach the Net F/T at {host}:{port}: {exc}"
            ) from exc
        return sock

    def _command(self, command: int, sample_count: int = RDT_INFINITE) -> bool:
        """Send one RDT request; a failure is recorded as a link error."""
        try:
            self._sock.send(encode_rdt_request(command, sample_count))
        except OSError as exc:
            self._link_failed(f"RDT request 0x{command:04x} to {self.address}: {exc}")
            return False
        return True

    def _start_streaming(self, timeout_s: float) -> bool:
        tries = max(1, round(timeout_s / _RESEND_S))
        for _ in range(tries):
            self._command(RDT_START)
            if self.wait_for_data(_RESEND_S):
                return True
        return False

    def _step(self) -> None:
        """Receive one datagram (or time out) and keep its record."""
        try:
            data = self._sock.recv(_RECV_BYTES)
        except TimeoutError:
            return
        except OSError as exc:  # e.g. ICMP port unreachable: the box is off or rebooting
            if not self._stop.is_set():
                self._link_failed(f"RDT receive from {self.address}: {exc}")
                self._stop.wait(0.02)
            return
        try:
            record = decode_rdt_record(data)
        except CodecError as exc:
            self._reject(str(exc))
            return
        if self._in_sequence(record.rdt_sequence):
            self._publish(scale_counts(record.counts, *self._scale), record.status)

    def _in_sequence(self, seq: int) -> bool:
        """False for a record older than the newest (UDP may reorder); counts lost records."""
        last, self._last_seq = self._last_seq, seq
        if last is None:
            return True
        step = (seq - last + 2**31) % 2**32 - 2**31  # signed difference, wrap-around safe
        if step < 1:
            self._last_seq = last
            self._reject(f"RDT record {seq} out of sequence (newest {last})")
            return False
        with self._lock:
            self.stats.lost += step - 1
        return True

    def bias(self, n_samples: int = 32, timeout_s: float = 1.0) -> None:
        """Send the bias command (0x0042) and let it settle (the box does not acknowledge it)."""
        if not self._command(RDT_BIAS):
            raise DeviceError(f"load cell: bias command not sent: {self._link_error}")
        self._settle("bias", timeout_s)

    def _stop_stream(self) -> None:
        self._command(RDT_STOP)

    def _release(self) -> None:
        self._sock.close()
