"""SerialLine against the emulated board over a pty: a reply already waiting counts."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("serial", reason="the valve board driver needs pyserial")

from softgrip_lab.devices.valveboard.protocol import (
    encode_command,
    find_ready,
    parse_reply,
    unframe,
)
from softgrip_lab.devices.valveboard.serial_line import SerialLine
from softgrip_lab.testing.valveboard.emulator import BoardEmulator
from softgrip_lab.testing.waiting import wait_until


@pytest.fixture
def line(tmp_path: Path) -> Iterator[SerialLine]:
    emu = BoardEmulator.pty(link=tmp_path / "ttyVALVES")
    port = SerialLine(emu.url, 115200, poll_s=0.01)
    try:
        while True:  # the board resets on open: boot noise, then READY
            got = port.read_line(time.monotonic() + 30)
            assert got is not None, "the emulated board never sent READY"
            if find_ready(got) is not None:
                break
        yield port
    finally:
        port.close()
        emu.close()


def _wait_for_bytes(port: SerialLine) -> None:
    """Until the reply sits in the OS buffer (a generous bound: only the order matters)."""
    wait_until(lambda: port._port.in_waiting, what="the reply in the OS buffer")


def test_a_reply_waiting_in_the_os_buffer_is_read_past_the_deadline(line: SerialLine) -> None:
    """The thread woke after its deadline (a busy machine) but the board had answered."""
    line.write(encode_command("V", 1))
    _wait_for_bytes(line)
    got = line.read_line(deadline_s=time.monotonic() - 1.0)
    assert got is not None, "the reply in the buffer was given up on"
    reply = parse_reply(unframe(got))
    assert reply.ok and reply.seq == 1


def test_nothing_waiting_past_the_deadline_is_none_at_once(line: SerialLine) -> None:
    started = time.monotonic()
    assert line.read_line(deadline_s=started - 1.0) is None
    line.write(encode_command("V", 2))  # the link still works afterwards
    got = line.read_line(time.monotonic() + 30)
    assert got is not None and parse_reply(unframe(got)).seq == 2
