"""CAN drivers vs emulators on python-can's virtual bus: scaling, signs, bias, faults."""

from __future__ import annotations

import time
import uuid
from collections.abc import Iterator

import can
import numpy as np
import pytest

from softgrip_lab.core.errors import ConfigError, DeviceError
from softgrip_lab.devices.loadcell.netcanoem import NetCanOem
from softgrip_lab.devices.loadcell.netft_can import NetFTCan
from softgrip_lab.testing import waiting
from softgrip_lab.testing.loadcell.emulators_can import NetCanOemEmulator, NetFTCanEmulator
from softgrip_lab.testing.waiting import wait_until

LOAD = [1.5, -2.25, 3.0, 0.125, -0.5, 0.05]


def raises_soon(cell: NetFTCan | NetCanOem, match: str) -> DeviceError:
    """The DeviceError ``read_wrench`` raises once the fault shows (polled)."""
    return waiting.raises_soon(cell.read_wrench, match, DeviceError)


@pytest.fixture
def channel() -> Iterator[str]:
    yield f"loadcell-{uuid.uuid4().hex[:8]}"


@pytest.fixture
def bus(channel: str) -> Iterator[can.BusABC]:
    b = can.Bus(channel=channel, interface="virtual")
    yield b
    b.shutdown()


@pytest.fixture
def netft(bus: can.BusABC, channel: str) -> Iterator[tuple[NetFTCan, NetFTCanEmulator]]:
    load = list(LOAD)
    emu = NetFTCanEmulator(
        bus,
        base_id=0x120,
        counts_per_force=1000,
        counts_per_torque=2000,
        wrench_source=lambda: load,
    )
    cell = NetFTCan(
        channel,
        "virtual",
        base_id=0x120,
        counts_per_force=1000,
        counts_per_torque=2000,
        rate_hz=500,
        max_age_s=0.1,
    )
    yield cell, emu
    cell.close()
    emu.close()


def approx6(values: list[float], tol: float = 2e-3) -> object:
    return pytest.approx(values, abs=tol)


def as6(cell: NetFTCan | NetCanOem) -> list[float]:
    w = cell.read_wrench()
    return [w.fx, w.fy, w.fz, w.tx, w.ty, w.tz]


# --- Net F/T CAN port ---------------------------------------------------------------------------


def test_netft_values_scaled_with_signs(netft: tuple[NetFTCan, NetFTCanEmulator]) -> None:
    cell, emu = netft
    assert as6(cell) == approx6(LOAD)
    wait_until(lambda: sum(1 for r in emu.requests if r == (0x120, b"\x02")) >= 5)


def test_netft_bias_command(netft: tuple[NetFTCan, NetFTCanEmulator]) -> None:
    cell, emu = netft
    cell.bias()
    assert (0x120, b"\x04") in emu.requests
    # the box does not acknowledge a bias: an answer to an earlier request may come after it
    wait_until(lambda: as6(cell) == approx6([0.0] * 6))
    emu.wrench_source = lambda: [2.5, -2.25, 3.0, 0.125, -0.5, 0.05]
    wait_until(lambda: abs(cell.read_wrench().fx - 1.0) < 2e-3)


def test_netft_stale_after_silence(netft: tuple[NetFTCan, NetFTCanEmulator]) -> None:
    cell, emu = netft
    emu.silent = True
    exc = raises_soon(cell, "stale; limit 100 ms")
    assert str(exc).startswith("load cell: no data for ")
    assert f"from the Net F/T at CAN base ID 0x120 on virtual:{cell.channel.split(':')[1]}" in str(
        exc
    )  # which sensor, on which channel


def test_netft_hands_every_sample_it_received(netft: tuple[NetFTCan, NetFTCanEmulator]) -> None:
    cell, _ = netft
    cell.drain_samples()
    before = cell.stats.samples
    wait_until(lambda: cell.stats.samples - before >= 10, what="10 samples")
    block = cell.drain_samples()
    got = cell.stats.samples - before
    assert got >= 10 and len(block) in (got, got + 1)  # one may land between the two counts
    np.testing.assert_allclose(block[:, 1:], np.tile([1.5, -2.25, 3.0], (len(block), 1)), atol=2e-3)
    assert (block[1:, 0] > block[:-1, 0]).all()


def test_netft_status_fault(netft: tuple[NetFTCan, NetFTCanEmulator]) -> None:
    cell, emu = netft
    emu.status = 0x8004
    exc = raises_soon(cell, "load cell status 0x8004")
    assert "bits 15, 2" in str(exc)


def test_netft_error_frame_reported(netft: tuple[NetFTCan, NetFTCanEmulator]) -> None:
    cell, emu = netft
    emu.send_error_frame()
    raises_soon(cell, "CAN error frame(s) since the last read")
    assert cell.stats.error_frames == 1
    assert as6(cell) == approx6(LOAD)


def test_netft_short_frame_rejected_reader_goes_on(
    netft: tuple[NetFTCan, NetFTCanEmulator],
) -> None:
    cell, emu = netft
    emu.short_frame_next()
    wait_until(lambda: cell.stats.rejected >= 2)  # the short base+5, then its orphan base+6
    assert (
        "7 data bytes" in cell.stats.last_rejected
        or "without its base+5" in cell.stats.last_rejected
    )
    before = cell.stats.samples
    wait_until(lambda: cell.stats.samples > before + 3)
    assert as6(cell) == approx6(LOAD)


def test_netft_no_answer_times_out(channel: str, bus: can.BusABC) -> None:
    t0 = time.monotonic()
    with pytest.raises(DeviceError, match=r"no short data .* base ID 0x120 .* within 0.2 s"):
        NetFTCan(
            channel,
            "virtual",
            base_id=0x120,
            counts_per_force=1,
            counts_per_torque=1,
            startup_timeout_s=0.2,
        )
    assert time.monotonic() - t0 < 2.0


def test_netft_base_id_checked(channel: str) -> None:
    with pytest.raises(ConfigError, match="base\\+6"):
        NetFTCan(channel, "virtual", base_id=0x7FC, counts_per_force=1, counts_per_torque=1)


def test_unknown_interface_is_device_error(channel: str) -> None:
    with pytest.raises(DeviceError, match="cannot open CAN bus nosuch:"):
        NetFTCan(channel, "nosuch", base_id=1, counts_per_force=1, counts_per_torque=1)


def test_close_stops_reader_and_shuts_bus(netft: tuple[NetFTCan, NetFTCanEmulator]) -> None:
    cell, _ = netft
    cell.close()
    assert cell._thread is not None and not cell._thread.is_alive()
    with pytest.raises(can.CanOperationError):
        cell._bus.send(can.Message(arbitration_id=1, is_extended_id=False))
    cell.close()  # idempotent


# --- NETCANOEM ----------------------------------------------------------------------------------


@pytest.fixture
def oem(bus: can.BusABC, channel: str) -> Iterator[tuple[NetCanOem, NetCanOemEmulator]]:
    load = list(LOAD)
    emu = NetCanOemEmulator(
        bus, base_id=0x0A, counts_per_force=1000, counts_per_torque=2000, wrench_source=lambda: load
    )
    cell = NetCanOem(channel, "virtual", base_id=0x0A, calibration=3, rate_hz=500, max_age_s=0.1)
    yield cell, emu
    cell.close()
    emu.close()


def test_oem_reads_calibration_from_board(oem: tuple[NetCanOem, NetCanOemEmulator]) -> None:
    cell, emu = oem
    assert emu.calibration == 3
    assert cell.matrix == emu.matrix.tolist()
    assert (cell.counts_per_force, cell.counts_per_torque) == (1000, 2000)


def test_oem_wrench_from_gauges_and_host_bias(oem: tuple[NetCanOem, NetCanOemEmulator]) -> None:
    cell, emu = oem
    emu.gauge_offset[:] = 0.0
    wait_until(lambda: abs(cell.read_wrench().fx - LOAD[0]) < 2e-3)
    assert as6(cell) == approx6(LOAD)
    emu.gauge_offset[:] = [500, -400, 300, -200, 100, 50]  # the unloaded transducer's zero
    wait_until(lambda: abs(cell.read_wrench().fx - LOAD[0]) > 0.1)
    cell.bias(n_samples=16)
    assert as6(cell) == approx6([0.0] * 6)
    emu.wrench_source = lambda: [x + 1.0 for x in LOAD]
    wait_until(lambda: abs(cell.read_wrench().fx - 1.0) < 2e-3)
    assert as6(cell) == approx6([1.0] * 6)


def test_oem_status_fault(oem: tuple[NetCanOem, NetCanOemEmulator]) -> None:
    cell, emu = oem
    emu.status = 0x8010
    exc = raises_soon(cell, "load cell status 0x8010")
    assert str(exc) == "load cell status 0x8010: supply voltage too high, any error"


def test_oem_stale_after_silence(oem: tuple[NetCanOem, NetCanOemEmulator]) -> None:
    cell, emu = oem
    emu.silent = True
    exc = raises_soon(cell, "stale; limit 100 ms")
    assert f"from the NETCANOEM at base 0x{cell.base_id:02x} on virtual:" in str(exc)


def test_oem_short_frame_rejected(oem: tuple[NetCanOem, NetCanOemEmulator]) -> None:
    cell, emu = oem
    emu.short_frame_next()
    wait_until(lambda: cell.stats.rejected >= 1)
    before = cell.stats.samples
    wait_until(lambda: cell.stats.samples > before + 3)


def test_oem_missing_board(channel: str, bus: can.BusABC) -> None:
    with pytest.raises(
        DeviceError, match="did not answer matrix row 0 \\(opcode 2\\) within 100 ms"
    ):
        NetCanOem(channel, "virtual", base_id=0x0B)


def test_oem_base_id_is_seven_bits(channel: str) -> None:
    with pytest.raises(ConfigError, match="not 7 bits"):
        NetCanOem(channel, "virtual", base_id=0x80)
