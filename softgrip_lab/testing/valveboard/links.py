"""The emulator's side of a serial link: a pty master, or a TCP server for ``socket://``.

A link knows whether a host has the port open (``peer()``), whether it just (re)opened it
(``take_reopened()``: where an Arduino's DTR auto-reset fires), reads with a timeout (``None``:
the host went away) and writes without ever blocking (a full host buffer drops bytes, as a
UART does).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import select
import socket
import struct
import termios
import tty
from pathlib import Path
from typing import Protocol


class Link(Protocol):
    """What the emulator needs from a transport."""

    url: str

    def peer(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` for a host to have the port open; True when one has."""
        ...

    def read(self, timeout_s: float) -> bytes | None:
        """Bytes from the host (maybe none); None when the host closed the port."""
        ...

    def take_reopened(self) -> bool:
        """True (once) when the host opened the port again since the last call."""
        ...

    def write(self, data: bytes) -> None:
        """Send bytes to the host, dropping them if it cannot take them."""
        ...

    def close(self) -> None:
        """Tear the link down: the host's reads and writes fail from now on."""
        ...


class PtyLink:
    """A pty pair: the emulator holds the master, the host opens the slave (or ``link``)."""

    def __init__(self, link: str | os.PathLike[str] | None = None) -> None:
        self._master, slave = os.openpty()
        tty.setraw(slave)  # no echo or CR/LF mangling before the host configures the port
        name = os.ttyname(slave)
        os.close(slave)  # from now on POLLHUP says "no host has the slave open"
        os.set_blocking(self._master, False)
        # Packet mode reports the host's input flush, which pyserial does on every open: that
        # is how a close and an immediate reopen (no hang-up seen in between) is noticed.
        fcntl.ioctl(self._master, termios.TIOCPKT, struct.pack("i", 1))
        self._reopened = False
        self._poll = select.poll()
        self._poll.register(self._master, select.POLLIN)
        self.url = name
        if link is not None:
            tmp = Path(f"{link}.tmp{os.getpid()}")
            tmp.unlink(missing_ok=True)
            tmp.symlink_to(name)
            os.replace(tmp, link)  # atomic, so a reconnecting host never sees a missing name
            self.url = str(link)

    def _events(self, timeout_s: float) -> int:
        """Poll the master; 0 on timeout."""
        found = self._poll.poll(max(0, int(timeout_s * 1000)))
        return found[0][1] if found else 0

    def peer(self, timeout_s: float) -> bool:
        """True while the slave is open somewhere (no hang-up on the master)."""
        if self._events(0) & select.POLLHUP:
            select.select([], [], [], timeout_s)  # hung up polls ready at once: wait instead
            return False
        return True

    def read(self, timeout_s: float) -> bytes | None:
        """Read what the host wrote; EIO or a hang-up means the host closed the slave."""
        ev = self._events(timeout_s)
        if ev & select.POLLIN:
            try:
                packet = os.read(self._master, 4097)
            except OSError as exc:
                return b"" if exc.errno == errno.EAGAIN else None
            if packet[:1] == b"\x00":  # TIOCPKT_DATA: host bytes follow
                return packet[1:]
            if packet and packet[0] & termios.TIOCPKT_FLUSHREAD:
                self._reopened = True
            return b""
        return None if ev & select.POLLHUP else b""

    def take_reopened(self) -> bool:
        """True (once) after the host flushed its input, i.e. opened the port."""
        reopened, self._reopened = self._reopened, False
        return reopened

    def write(self, data: bytes) -> None:
        """Write to the master; a closed slave or a full buffer drops the bytes."""
        with contextlib.suppress(OSError):
            os.write(self._master, data)

    def close(self) -> None:
        """Close the master: the slave's name disappears, the host's I/O raises."""
        with contextlib.suppress(OSError):
            os.close(self._master)


class TcpLink:
    """A TCP server on 127.0.0.1 that serves one host at a time (pyserial's ``socket://``)."""

    def __init__(self, port: int = 0) -> None:
        self._server = socket.create_server(("127.0.0.1", port))  # SO_REUSEADDR: restartable
        self.port = self._server.getsockname()[1]
        self.url = f"socket://127.0.0.1:{self.port}"
        self._client: socket.socket | None = None

    def peer(self, timeout_s: float) -> bool:
        """Accept a host if one is connecting."""
        if self._client is not None:
            return True
        ready, _, _ = select.select([self._server], [], [], timeout_s)
        if not ready:
            return False
        try:
            self._client, _ = self._server.accept()
        except OSError:
            return False
        self._client.setblocking(False)
        return True

    def read(self, timeout_s: float) -> bytes | None:
        """Bytes from the host; None once it disconnected."""
        if self._client is None:
            return None
        ready, _, _ = select.select([self._client], [], [], timeout_s)
        if not ready:
            return b""
        try:
            data = self._client.recv(4096)
        except BlockingIOError:
            return b""
        except OSError:
            data = b""
        if not data:
            self._drop_client()
            return None
        return data

    def take_reopened(self) -> bool:
        """Never: a TCP host that reconnects is a new connection."""
        return False

    def write(self, data: bytes) -> None:
        """Send to the host if it can take the bytes now."""
        if self._client is not None:
            with contextlib.suppress(OSError):
                self._client.send(data)

    def _drop_client(self) -> None:
        """Close the host's connection."""
        if self._client is not None:
            with contextlib.suppress(OSError):
                self._client.shutdown(socket.SHUT_RDWR)
            self._client.close()
            self._client = None

    def close(self) -> None:
        """Close the connection and stop listening."""
        self._drop_client()
        self._server.close()
