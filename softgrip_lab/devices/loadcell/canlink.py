"""The CAN side shared by the Net F/T CAN port and NETCANOEM drivers: a polled reader on python-can.

python-can's exceptions are converted here, once, into :class:`DeviceError` (opening the bus) or
recorded as link errors that a stale-data report quotes (sending and receiving while streaming).
"""

from __future__ import annotations

import threading
import time
from typing import Any

import can

from softgrip_lab.core.errors import DeviceError
from softgrip_lab.devices.loadcell.streaming import StreamingLoadCell


def open_bus(channel: str, interface: str, bitrate: int, **options: Any) -> can.BusABC:
    """A python-can bus, or a :class:`DeviceError` naming the interface and channel."""
    try:
        return can.Bus(channel=channel, interface=interface, bitrate=bitrate, **options)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise DeviceError(f"load cell: cannot open CAN bus {interface}:{channel}: {exc}") from exc


def frame(arbitration_id: int, data: bytes) -> can.Message:
    """An 11-bit data frame (the ATI boards use standard IDs only)."""
    return can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False)


def describe_error_frame(msg: can.Message) -> str:
    """A CAN error frame in one line: its error-class ID and data bytes."""
    return f"error frame id 0x{msg.arbitration_id:x} data [{msg.data.hex(' ')}]"


class PolledCanLoadCell(StreamingLoadCell):
    """A CAN load cell that answers requests: the reader sends one per period, then collects.

    Subclasses give ``_request()`` (the frame that asks for one sample) and ``_on_frame(msg)``
    (decode an answer, calling ``_publish`` or ``_reject``).
    """

    def __init__(
        self, channel: str, interface: str, bitrate: int, rate_hz: float, **base: Any
    ) -> None:
        super().__init__(**base)
        self.channel = f"{interface}:{channel}"
        self._period_s = 1.0 / rate_hz
        self._send_lock = threading.Lock()
        self._bus = open_bus(channel, interface, bitrate)

    def _request(self) -> can.Message:
        raise NotImplementedError

    def _on_frame(self, msg: can.Message) -> None:
        raise NotImplementedError

    def _send(self, msg: can.Message) -> bool:
        """Send one frame; a failure is recorded as a link error (the reader keeps polling)."""
        try:
            with self._send_lock:
                self._bus.send(msg, timeout=self._period_s)
        except can.CanError as exc:
            self._link_failed(f"CAN send on {self.channel}: {exc}")
            return False
        return True

    def _recv(self, timeout_s: float) -> can.Message | None:
        """One frame or None; a failure is recorded and waited out for one period."""
        try:
            return self._bus.recv(timeout=timeout_s)
        except can.CanError as exc:
            self._link_failed(f"CAN receive on {self.channel}: {exc}")
            self._stop.wait(self._period_s)
            return None

    def _step(self) -> None:
        """One poll: request a sample, then handle every frame until the next period starts."""
        deadline = time.monotonic() + self._period_s
        self._send(self._request())
        while not self._stop.is_set():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return
            msg = self._recv(remaining)
            if msg is not None:
                self._dispatch(msg)

    def _dispatch(self, msg: can.Message) -> None:
        if msg.is_error_frame:
            self._error_frame(describe_error_frame(msg))
        elif not msg.is_remote_frame:
            self._on_frame(msg)

    def query(self, msg: can.Message, answers: set[int], timeout_s: float) -> dict[int, bytes]:
        """Send ``msg`` and collect one frame per ID in ``answers`` (before the reader starts)."""
        if not self._send(msg):
            raise DeviceError(f"load cell: {self._link_error}")
        got: dict[int, bytes] = {}
        deadline = time.monotonic() + timeout_s
        while set(got) != answers and (remaining := deadline - time.monotonic()) > 0:
            reply = self._recv(remaining)
            if reply is None or reply.is_error_frame or reply.arbitration_id not in answers:
                continue
            got[reply.arbitration_id] = bytes(reply.data)
        return got

    def _release(self) -> None:
        try:
            self._bus.shutdown()
        except can.CanError as exc:
            raise DeviceError(f"load cell: closing CAN bus {self.channel}: {exc}") from exc
