"""Lines over a pyserial port: the one place where pyserial's errors become DeviceErrors.

pyserial is imported when a port is opened, so softgrip-lab imports without the ``[lab]`` extra.
Its ``SerialException`` derives from ``OSError``; both are turned into :class:`LinkLost` here.
"""

from __future__ import annotations

import time
from types import ModuleType
from typing import Any

from softgrip_lab.core.errors import ConfigError, DeviceError
from softgrip_lab.core.extras import optional_module
from softgrip_lab.devices.valveboard.protocol import MAX_REPLY_LINE


class LinkLost(DeviceError):
    """The serial link broke (port vanished, socket closed); pyserial's error is the cause."""


def pyserial() -> ModuleType:
    """The ``serial`` module, or a ConfigError saying how to install it."""
    return optional_module(
        "serial",
        "the valve board driver needs pyserial: pip install 'softgrip-lab[lab]' (or pyserial)",
    )


class SerialLine:
    """An open port read and written line by line; reads poll in ``poll_s`` slices."""

    def __init__(self, url: str, baud: int, poll_s: float, write_timeout_s: float = 0.5) -> None:
        self.url = url
        self.overlong = 0
        self.last_write_s = 0.0
        self._rx = bytearray()
        serial = pyserial()
        try:
            # exclusive: a second sglab process cannot drive (and reset) the same board
            self._port: Any = serial.serial_for_url(
                url, baudrate=baud, timeout=poll_s, write_timeout=write_timeout_s, exclusive=True
            )
        except ValueError as exc:  # a malformed URL or baud rate: no retry will fix it
            raise ConfigError(f"valve board port {url!r}: {exc}") from exc
        except OSError as exc:
            raise LinkLost(f"valve board on {url}: cannot open the port: {exc}") from exc

    def read_line(self, deadline_s: float) -> bytes | None:
        """The next line (without CR LF), or None if none is complete by ``deadline_s``."""
        while True:
            line = self._take_line()
            if line is not None:
                return line
            if time.monotonic() >= deadline_s:
                # a reply already in the OS buffer is in time, however late this thread woke
                self._rx += self._read(block=False)
                return self._take_line()
            self._rx += self._read()

    def _take_line(self) -> bytes | None:
        """The first complete line of what was read, taken out of the buffer."""
        nl = self._rx.find(b"\n")
        if nl >= 0:
            line = bytes(self._rx[:nl]).rstrip(b"\r")
            del self._rx[: nl + 1]
            return line
        if len(self._rx) > MAX_REPLY_LINE:  # noise without newlines: drop, don't hoard
            self.overlong += 1
            self._rx.clear()
        return None

    def _read(self, block: bool = True) -> bytes:
        """What the port has, waiting at most one poll slice for the first byte (no wait
        without ``block``)."""
        try:
            waiting = self._port.in_waiting
            if not waiting and not block:
                return b""
            return self._port.read(waiting or 1)
        except OSError as exc:
            raise LinkLost(f"valve board on {self.url}: link lost: {exc}") from exc

    def write(self, data: bytes) -> None:
        """Hand ``data`` to the OS (no tcdrain: it can hang on a stuck USB device)."""
        try:
            self._port.write(data)
        except OSError as exc:
            raise LinkLost(f"valve board on {self.url}: link lost: {exc}") from exc
        self.last_write_s = time.monotonic()

    def close(self) -> None:
        """Close the port; errors from an already-dead port are of no interest now."""
        # pyserial's socket:// port skips closing its socket when shutdown() fails (a peer
        # that already hung up): close it here too, so a reconnecting driver leaks no socket
        sock = getattr(self._port, "_socket", None)
        try:
            self._port.close()
        except OSError:
            pass
        finally:
            if sock is not None:
                sock.close()
