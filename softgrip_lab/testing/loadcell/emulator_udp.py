"""An emulated Net F/T box speaking RDT over UDP on loopback, for tests and rehearsals.

It binds ``host:port`` (port 0 picks a free one; see :attr:`NetFTUdpEmulator.address`), obeys
start (sample count 0 = until stopped), stop and bias requests, and streams 36-byte records at
``rate_hz`` to whoever asked. Forces come from ``wrench_source()`` (N, N m). Fault injection:
``silent`` (send nothing, ignore requests), ``status`` (the status word sent),
``corrupt_next(length)`` (one packet of the wrong length), ``malformed`` (every packet one byte
short while set), ``extra_load`` (N, N m added to the source: an overload), ``stop_streaming()``
(as if told to stop).
"""

from __future__ import annotations

import select
import socket
import threading
import time
from collections.abc import Callable, Sequence
from typing import Self

from softgrip_lab.devices.loadcell import codec

WrenchSource = Callable[[], Sequence[float]]


def _zero() -> tuple[float, ...]:
    return (0.0,) * 6


class NetFTUdpEmulator:
    """A Net F/T box on UDP: RDT requests in, RDT records out."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 0,
        counts_per_force: float = 1e6,
        counts_per_torque: float = 1e6,
        wrench_source: WrenchSource | None = None,
        rate_hz: float = 1000.0,
    ) -> None:
        self.wrench_source = wrench_source or _zero
        self.scale = (counts_per_force, counts_per_torque)
        self.period_s = 1.0 / rate_hz
        self.silent = False
        self.malformed = False
        self.status = 0
        self.extra_load: tuple[float, ...] = (0.0,) * 6
        self.commands: list[tuple[int, int]] = []
        self.packets_sent = 0
        self.bias_counts: codec.Counts6 = (0, 0, 0, 0, 0, 0)
        self._peer: tuple[str, int] | None = None
        self._remaining: int | None = None  # None: not streaming; 0: until stopped
        self._corrupt: int | None = None
        self._ft_seq = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((host, port))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="netft-udp-emulator", daemon=True)
        self._thread.start()

    @property
    def address(self) -> tuple[str, int]:
        """The ``(host, port)`` the emulator listens on."""
        return self._sock.getsockname()

    @property
    def streaming(self) -> bool:
        """True while a start request is being served."""
        return self._remaining is not None

    def corrupt_next(self, length: int = 35) -> None:
        """Send the next packet with ``length`` bytes instead of 36."""
        self._corrupt = length

    def stop_streaming(self) -> None:
        """Stop as if a stop request had arrived (a new start request restarts it)."""
        self._remaining = None

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            wait = max(0.0, next_t - time.monotonic()) if self.streaming else 0.02
            readable, _, _ = select.select([self._sock], [], [], wait)
            if readable:
                self._handle(*self._sock.recvfrom(64))
            if self.streaming and time.monotonic() >= next_t:
                next_t = max(next_t + self.period_s, time.monotonic() - self.period_s)
                self._stream_one()

    def _handle(self, data: bytes, peer: tuple[str, int]) -> None:
        if self.silent:
            return
        try:
            command, count = codec.decode_rdt_request(data)
        except codec.CodecError:
            return  # the box ignores what it cannot parse
        self.commands.append((command, count))
        if command == codec.RDT_START:
            self._peer, self._remaining = peer, count
        elif command == codec.RDT_STOP:
            self._remaining = None
        elif command == codec.RDT_BIAS:
            self.bias_counts = codec.to_counts(self.wrench_source(), *self.scale)

    def _record(self) -> bytes:
        load = [w + e for w, e in zip(self.wrench_source(), self.extra_load, strict=True)]
        raw = codec.to_counts(load, *self.scale)
        counts = tuple(r - b for r, b in zip(raw, self.bias_counts, strict=True))
        self._ft_seq += 1
        record = codec.RdtRecord(self.packets_sent + 1, self._ft_seq, self.status, counts)  # type: ignore[arg-type]
        return codec.encode_rdt_record(record)

    def _stream_one(self) -> None:
        if self.silent or self._peer is None:
            return
        packet = self._record()
        if self._corrupt is not None:
            packet, self._corrupt = (packet * 2)[: self._corrupt], None
        elif self.malformed:
            packet = packet[:-1]
        try:
            self._sock.sendto(packet, self._peer)
        except OSError:
            return  # the requester went away; a real box keeps streaming into the void
        self.packets_sent += 1
        if self._remaining:
            self._remaining -= 1
            if self._remaining == 0:
                self._remaining = None

    def close(self) -> None:
        """Stop the emulator and free its port."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._sock.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
