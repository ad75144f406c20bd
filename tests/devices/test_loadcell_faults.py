"""The load-cell emulators' injected faults (malformed packets, an extra load beyond the rated
range), and the twin's load cell showing each fault in the driver's exact words."""

from __future__ import annotations

import uuid
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from softgrip_lab.core.errors import DeviceError
from softgrip_lab.devices.loadcell.netft_udp import NetFTUdp
from softgrip_lab.devices.loadcell.streaming import GAMMA_RANGE
from softgrip_lab.sim.drivers import SimLoadCell
from softgrip_lab.sim.params import SimParams
from softgrip_lab.sim.world import Scene, SimWorld
from softgrip_lab.testing.hil import NetFTFaults
from softgrip_lab.testing.loadcell.emulator_udp import NetFTUdpEmulator
from softgrip_lab.testing.waiting import raises_soon, succeeds, wait_until

LOAD = [1.5, -2.25, 3.0, 0.125, -0.5, 0.05]
OVERLOAD = (0.0, 0.0, 150.0, 0.0, 0.0, 0.0)


def error_soon(read: Callable[[], Any], match: str) -> str:
    """The text of the DeviceError ``read()`` raises once it contains ``match`` (polled)."""
    return str(raises_soon(read, match, DeviceError))


def recovers(read: Callable[[], Any]) -> None:
    """Poll until ``read()`` succeeds again."""
    wait_until(succeeds(read, DeviceError), what="the reading to recover")


@pytest.fixture
def box() -> Iterator[tuple[NetFTUdp, NetFTUdpEmulator]]:
    emu = NetFTUdpEmulator(counts_per_force=1e6, counts_per_torque=1e6, wrench_source=lambda: LOAD)
    cell = NetFTUdp(
        *emu.address, counts_per_force=1e6, counts_per_torque=1e6, max_age_s=0.1, ranges=GAMMA_RANGE
    )
    yield cell, emu
    cell.close()
    emu.close()


def _twin_cell() -> SimLoadCell:
    return SimLoadCell(SimWorld(SimParams(), Scene(), 0.1, seed=0))


def test_malformed_packets_go_stale_and_the_message_says_why(box) -> None:
    cell, emu = box
    NetFTFaults(emu).start_fault("error_frame", None)
    text = error_soon(cell.read_wrench, "stale")
    assert (
        "frame(s) rejected since the last sample (last: RDT packet of 35 bytes (expected 36))"
        in text
    )
    NetFTFaults(emu).end_fault("error_frame")
    recovers(cell.read_wrench)
    assert cell.read_wrench().fx == pytest.approx(LOAD[0], abs=1e-5)


def test_an_extra_load_beyond_the_rated_range_is_an_overload(box) -> None:
    cell, emu = box
    emu.extra_load = OVERLOAD
    text = error_soon(cell.read_wrench, "overload")
    assert text == "load cell overload: fz = 153.000 N beyond the rated +/-100 N"
    emu.extra_load = (0.0,) * 6
    recovers(cell.read_wrench)


@pytest.mark.parametrize("fault", ["status_fault", "overload"])
def test_the_twin_says_what_the_udp_driver_says(fault: str, box) -> None:
    cell, emu = box
    NetFTFaults(emu).start_fault(fault, None)
    driver = error_soon(cell.read_wrench, "load cell")
    twin = _twin_cell()
    twin.start_fault(fault, None)
    with pytest.raises(DeviceError) as info:
        twin.read_wrench()
    if fault == "overload":  # the same check and text; only the load differs
        assert str(info.value).split(" = ")[0] == driver.split(" = ")[0]
        assert str(info.value).endswith("N beyond the rated +/-100 N")
    else:
        assert str(info.value) == driver


def test_the_twin_goes_stale_after_max_age() -> None:
    world = SimWorld(SimParams(), Scene(), 0.1, seed=0)
    twin = SimLoadCell(world)
    twin.start_fault("timeout", None)
    twin.read_wrench()  # the sample of this very tick is still fresh
    world.step()
    with pytest.raises(
        DeviceError, match=r"^load cell: no data for 100 ms \(stale; limit 50 ms\)$"
    ):
        twin.read_wrench()
    twin.end_fault("timeout")
    twin.read_wrench()


# --- CAN --------------------------------------------------------------------------------------

can = pytest.importorskip("can", reason="the CAN drivers need python-can")


@pytest.fixture
def channel() -> str:
    return f"faults-{uuid.uuid4().hex[:8]}"


@pytest.fixture
def bus(channel: str) -> Iterator[Any]:
    b = can.Bus(channel=channel, interface="virtual")
    yield b
    b.shutdown()


def test_can_error_frames_read_the_same_on_the_twin(bus, channel) -> None:
    from softgrip_lab.devices.loadcell.netft_can import NetFTCan
    from softgrip_lab.testing.loadcell.emulators_can import NetFTCanEmulator

    with NetFTCanEmulator(bus, base_id=0x120, wrench_source=lambda: LOAD) as emu:
        cell = NetFTCan(
            channel,
            "virtual",
            base_id=0x120,
            counts_per_force=1000,
            counts_per_torque=1000,
            rate_hz=500,
            max_age_s=0.1,
        )
        try:
            emu.send_error_frame()
            driver = error_soon(cell.read_wrench, "CAN error frame")
        finally:
            cell.close()
    twin = _twin_cell()
    twin.start_fault("error_frame", None)
    with pytest.raises(DeviceError) as info:
        twin.read_wrench()
    assert str(info.value) == driver


@pytest.mark.parametrize("board", ["netft_can", "netcanoem"])
def test_can_boards_overload_with_an_extra_load(board: str, bus, channel) -> None:
    from softgrip_lab.devices.loadcell.netcanoem import NetCanOem
    from softgrip_lab.devices.loadcell.netft_can import NetFTCan
    from softgrip_lab.testing.loadcell.emulators_can import NetCanOemEmulator, NetFTCanEmulator

    if board == "netft_can":
        emu: Any = NetFTCanEmulator(
            bus,
            base_id=0x120,
            counts_per_force=100,
            counts_per_torque=100,
            wrench_source=lambda: LOAD,
        )
        cell: Any = NetFTCan(
            channel,
            "virtual",
            base_id=0x120,
            counts_per_force=100,
            counts_per_torque=100,
            rate_hz=500,
            max_age_s=0.1,
            ranges=GAMMA_RANGE,
        )
    else:
        # 100 counts per unit: 150 N stays inside the board's 16-bit gauges
        emu = NetCanOemEmulator(
            bus,
            base_id=0x0A,
            counts_per_force=100,
            counts_per_torque=100,
            gauge_offset=(0,) * 6,
            wrench_source=lambda: LOAD,
        )
        cell = NetCanOem(
            channel, "virtual", base_id=0x0A, rate_hz=500, max_age_s=0.1, ranges=GAMMA_RANGE
        )
    try:
        recovers(cell.read_wrench)
        emu.extra_load = OVERLOAD
        text = error_soon(cell.read_wrench, "overload")
        assert text.startswith("load cell overload: fz = 15") and text.endswith(
            "beyond the rated +/-100 N"
        )
        emu.extra_load = (0.0,) * 6
        recovers(cell.read_wrench)
    finally:
        cell.close()
        emu.close()
