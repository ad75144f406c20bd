"""The RDT/UDP driver vs the emulator (and a hand-driven fake box) on loopback."""

from __future__ import annotations

import socket
import struct
import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest

from softgrip_lab.core.errors import DeviceError
from softgrip_lab.devices.loadcell.netft_udp import NetFTUdp
from softgrip_lab.testing import waiting
from softgrip_lab.testing.loadcell.emulator_udp import NetFTUdpEmulator
from softgrip_lab.testing.waiting import wait_until

LOAD = [1.5, -2.25, 3.0, 0.125, -0.5, 0.05]


def raises_soon(cell: NetFTUdp, match: str) -> DeviceError:
    """The DeviceError ``read_wrench`` raises once the fault shows (polled)."""
    return waiting.raises_soon(cell.read_wrench, match, DeviceError)


def as6(cell: NetFTUdp) -> list[float]:
    w = cell.read_wrench()
    return [w.fx, w.fy, w.fz, w.tx, w.ty, w.tz]


@pytest.fixture
def box() -> Iterator[tuple[NetFTUdp, NetFTUdpEmulator]]:
    load = list(LOAD)
    emu = NetFTUdpEmulator(counts_per_force=1e6, counts_per_torque=1e5, wrench_source=lambda: load)
    host, port = emu.address
    cell = NetFTUdp(host, port, counts_per_force=1e6, counts_per_torque=1e5, max_age_s=0.1)
    yield cell, emu
    cell.close()
    emu.close()


def test_start_streaming_and_values(box: tuple[NetFTUdp, NetFTUdpEmulator]) -> None:
    cell, emu = box
    assert emu.commands[0] == (0x0002, 0)
    assert as6(cell) == pytest.approx(LOAD, abs=1e-5)
    wait_until(lambda: cell.stats.samples > 20)


def test_bias_command(box: tuple[NetFTUdp, NetFTUdpEmulator]) -> None:
    cell, emu = box
    cell.bias()
    assert (0x0042, 0) in emu.commands
    # the box does not acknowledge a bias: a record sent before it may still be read once
    wait_until(lambda: as6(cell) == pytest.approx([0.0] * 6, abs=1e-5))
    emu.wrench_source = lambda: [x - 0.5 for x in LOAD]
    wait_until(lambda: abs(cell.read_wrench().fz + 0.5) < 1e-5)


def test_close_sends_stop(box: tuple[NetFTUdp, NetFTUdpEmulator]) -> None:
    cell, emu = box
    cell.close()
    wait_until(lambda: (0x0000, 0) in emu.commands and not emu.streaming)
    assert cell._thread is not None and not cell._thread.is_alive()


def test_stale_when_box_goes_silent(box: tuple[NetFTUdp, NetFTUdpEmulator]) -> None:
    cell, emu = box
    emu.silent = True
    exc = raises_soon(cell, "(stale; limit 100 ms)")
    assert str(exc).startswith("load cell: no data for ")
    host, port = emu.address
    assert f"(stale; limit 100 ms) from the Net F/T at {host}:{port}" in str(exc)


def test_every_received_sample_is_handed_on_with_its_trial_time() -> None:
    """drain_samples: every RDT record, timed on the trial clock (here one that reads 100 s
    behind the monotonic clock)."""
    emu = NetFTUdpEmulator(
        counts_per_force=1e6, counts_per_torque=1e6, wrench_source=lambda: LOAD, rate_hz=1000.0
    )
    host, port = emu.address
    cell = NetFTUdp(
        host,
        port,
        counts_per_force=1e6,
        counts_per_torque=1e6,
        trial_clock=lambda: time.monotonic() - 100.0,
    )
    try:
        cell.drain_samples()
        before, t0 = cell.stats.samples, time.monotonic()
        wait_until(lambda: cell.stats.samples - before >= 30, what="30 samples")
        block = cell.drain_samples()
        got = cell.stats.samples - before
        assert got >= 30 and len(block) in (got, got + 1)
        np.testing.assert_allclose(block[:, 1:], np.tile(LOAD[:3], (len(block), 1)), atol=1e-6)
        assert (np.diff(block[:, 0]) > 0).all()
        assert t0 - 100.0 - 0.05 <= block[0, 0] and block[-1, 0] <= time.monotonic() - 100.0
    finally:
        cell.close()
        emu.close()


def test_a_stream_that_died_during_setup_is_stale_at_trial_start() -> None:
    """The engine's clock restarts at 0 when the trial starts; staleness is judged on the
    monotonic clock, so samples from the device setup do not look fresh afterwards."""
    from softgrip_lab.rig.assembly import build_rig
    from softgrip_lab.rig.rigfile import RigFile

    emu = NetFTUdpEmulator(counts_per_force=1e6, counts_per_torque=1e6, wrench_source=lambda: LOAD)
    host, port = emu.address
    rig = RigFile.model_validate(
        {
            "clock": "realtime",
            "devices": {
                "loadcell": {
                    "driver": "netft_udp",
                    "host": host,
                    "port": port,
                    "max_age_s": 0.05,
                    "counts_per_force": 1e6,
                    "counts_per_torque": 1e6,
                }
            },
        }
    )
    built = build_rig(rig, None, 0)
    try:
        time.sleep(0.3)  # setup goes on: the clock counts from the rig's assembly...
        emu.silent = True  # ...and the stream dies during it
        time.sleep(0.4)
        built.clock.start()  # trial time 0
        with pytest.raises(
            DeviceError,
            match=rf"stale; limit 50 ms\) from the Net F/T at "
            rf"{host}:{port}",
        ):
            built.read()
    finally:
        built.close()
        emu.close()


def test_stale_when_stream_stops(box: tuple[NetFTUdp, NetFTUdpEmulator]) -> None:
    cell, emu = box
    emu.stop_streaming()
    raises_soon(cell, "stale")


def test_status_fault(box: tuple[NetFTUdp, NetFTUdpEmulator]) -> None:
    cell, emu = box
    emu.status = 0x80000004
    exc = raises_soon(cell, "load cell status 0x80000004")
    assert "bits 31, 2" in str(exc)


@pytest.mark.parametrize("length", [35, 37, 8])
def test_wrong_length_packet_rejected_and_counted(
    box: tuple[NetFTUdp, NetFTUdpEmulator], length: int
) -> None:
    cell, emu = box
    emu.corrupt_next(length)
    wait_until(lambda: cell.stats.rejected == 1)
    assert f"RDT packet of {length} bytes (expected 36)" == cell.stats.last_rejected
    before = cell.stats.samples
    wait_until(lambda: cell.stats.samples > before + 5)
    assert as6(cell) == pytest.approx(LOAD, abs=1e-5)


def test_start_resent_when_lost() -> None:
    with NetFTUdpEmulator(wrench_source=lambda: LOAD) as emu:
        emu.silent = True  # the first start requests are "lost"
        threading.Timer(0.25, lambda: setattr(emu, "silent", False)).start()
        cell = NetFTUdp(*emu.address, counts_per_force=1e6, counts_per_torque=1e6)
        try:
            assert cell.read_wrench().fx == pytest.approx(1.5)
        finally:
            cell.close()


def test_no_box_times_out() -> None:
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()  # nothing listens there now
    with pytest.raises(
        DeviceError,
        match=rf"no RDT data from the Net F/T at 127.0.0.1:{port} "
        r"within 0.3 s",
    ):
        NetFTUdp("127.0.0.1", port, counts_per_force=1, counts_per_torque=1, startup_timeout_s=0.3)


def test_bad_host_is_device_error() -> None:
    with pytest.raises(DeviceError, match="cannot reach the Net F/T at no-such-host.invalid"):
        NetFTUdp("no-such-host.invalid", counts_per_force=1, counts_per_torque=1)


# --- a fake box driven packet by packet ---------------------------------------------------------


@pytest.fixture
def fake_box() -> Iterator[socket.socket]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(2.0)
    yield sock
    sock.close()


def _connect(fake: socket.socket) -> tuple[NetFTUdp, tuple[str, int]]:
    """Start the driver against the fake box, answering its start request by hand."""
    result: dict[str, object] = {}

    def serve() -> None:
        request, peer = fake.recvfrom(64)
        result["request"], result["peer"] = request, peer
        fake.sendto(struct.pack(">III6i", 1, 1, 0, 0, 0, 0, 0, 0, 0), peer)

    server = threading.Thread(target=serve)
    server.start()
    cell = NetFTUdp(
        *fake.getsockname(), counts_per_force=1000, counts_per_torque=100, max_age_s=1.0
    )
    server.join()
    assert result["request"] == bytes.fromhex("1234 0002 00000000")
    return cell, result["peer"]  # type: ignore[return-value]


def test_hand_built_records_sequence_checked(fake_box: socket.socket) -> None:
    cell, peer = _connect(fake_box)
    try:
        fake_box.sendto(struct.pack(">III6i", 5, 9, 0, 1000, -2000, 0, 50, 0, -25), peer)
        wait_until(lambda: cell.stats.samples == 2)
        w = cell.read_wrench()
        assert (w.fx, w.fy, w.tx, w.tz) == (1.0, -2.0, 0.5, -0.25)
        assert cell.stats.lost == 3  # records 2..4 never came
        fake_box.sendto(struct.pack(">III6i", 4, 8, 0, 7, 7, 7, 7, 7, 7), peer)  # late, older
        wait_until(lambda: cell.stats.rejected == 1)
        assert "out of sequence" in cell.stats.last_rejected
        assert cell.read_wrench().fx == 1.0
    finally:
        cell.close()
    assert fake_box.recvfrom(64)[0] == bytes.fromhex("1234 0000 00000000")
