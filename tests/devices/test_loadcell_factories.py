"""The load-cell registry entries: settings checked, devices built from rig-file dicts."""

from __future__ import annotations

import sys
import time
import uuid
from collections.abc import Iterator
from types import SimpleNamespace
from typing import Any

import can
import pytest

import softgrip_lab.devices.loadcell  # noqa: F401  (registers the drivers)
from softgrip_lab.core.errors import ConfigError, DeviceError
from softgrip_lab.devices.driver_registry import drivers
from softgrip_lab.devices.loadcell import factories
from softgrip_lab.testing.loadcell.emulator_udp import NetFTUdpEmulator
from softgrip_lab.testing.loadcell.emulators_can import NetCanOemEmulator, NetFTCanEmulator
from softgrip_lab.testing.waiting import raises_soon, wait_until

LOAD = [1.5, -2.25, 3.0, 0.125, -0.5, 0.05]


class TrialClock:
    """A real-time engine clock: seconds since it was made."""

    def __init__(self) -> None:
        self.t0 = time.monotonic()

    def now(self) -> float:
        return time.monotonic() - self.t0


def realtime_env() -> Any:
    return SimpleNamespace(rig=SimpleNamespace(simulated=False), clock=TrialClock())


@pytest.fixture
def udp_box() -> Iterator[NetFTUdpEmulator]:
    with NetFTUdpEmulator(wrench_source=lambda: LOAD) as emu:
        yield emu


def udp_spec(emu: NetFTUdpEmulator, **extra: Any) -> dict[str, Any]:
    host, port = emu.address
    return {
        "driver": "netft_udp",
        "host": host,
        "port": port,
        "counts_per_force": 1e6,
        "counts_per_torque": 1e6,
        **extra,
    }


def test_registered() -> None:
    names = {name for (role, name) in drivers() if role == "loadcell"}
    assert {"netft_can", "netcanoem", "netft_udp"} <= names


def test_unknown_setting_suggests() -> None:
    with pytest.raises(
        ConfigError,
        match=r"\(netft_udp\): unknown setting 'counts_per_forse'; "
        r"did you mean 'counts_per_force'\?",
    ):
        factories.make_netft_udp({"driver": "netft_udp", "host": "x", "counts_per_forse": 1}, None)


def test_required_setting() -> None:
    with pytest.raises(ConfigError, match="setting 'channel' is required"):
        factories.make_netcanoem({"driver": "netcanoem", "base_id": 1}, None)


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("counts_per_force", 0, "'counts_per_force' must be a number > 0"),
        ("port", 70000, "'port' must be an integer in 1..65535"),
        ("range_N", [1, 2], "'range_N' must be a number > 0 or a list of three"),
        ("bias_on_start", "yes", "'bias_on_start' must be true or false"),
        ("host", "", "'host' must be a non-empty string"),
    ],
)
def test_bad_values(key: str, value: Any, match: str) -> None:
    spec = {
        "driver": "netft_udp",
        "host": "127.0.0.1",
        "counts_per_force": 1,
        "counts_per_torque": 1,
        key: value,
    }
    with pytest.raises(ConfigError, match=match):
        factories.make_netft_udp(spec, None)


def test_udp_from_spec_uses_engine_clock(udp_box: NetFTUdpEmulator) -> None:
    cell = factories.make_netft_udp(udp_spec(udp_box, max_age_s=0.5), realtime_env())
    try:
        w = cell.read_wrench()
        assert w.fx == pytest.approx(1.5) and 0.0 <= w.t_s < 5.0  # trial time, not monotonic
    finally:
        cell.close()


def test_bias_on_start_and_overload_range(udp_box: NetFTUdpEmulator) -> None:
    cell = factories.make_netft_udp(udp_spec(udp_box, bias_on_start=True, range_N=[1, 1, 2]), None)
    try:
        assert (0x0042, 0) in udp_box.commands
        # an unacknowledged bias: earlier records may still be read for a while
        wait_until(lambda: abs(cell.read_wrench().fx) < 1e-5, what="the bias to show")
        udp_box.wrench_source = lambda: [x + 2.5 for x in LOAD]  # now +2.5 N on every axis
        exc = raises_soon(cell.read_wrench, "", DeviceError)  # the first error it raises
        assert str(exc) == "load cell overload: fx = 2.500 N beyond the rated +/-1 N"
    finally:
        cell.close()


def test_can_drivers_from_spec() -> None:
    channel = f"factories-{uuid.uuid4().hex[:8]}"
    buses = [can.Bus(channel=channel, interface="virtual") for _ in range(2)]  # one per reader
    netft = NetFTCanEmulator(buses[0], base_id=0x40, wrench_source=lambda: LOAD)
    oem = NetCanOemEmulator(buses[1], base_id=0x05, wrench_source=lambda: LOAD)
    common = {"channel": channel, "interface": "virtual"}
    a = factories.make_netft_can(
        {
            "driver": "netft_can",
            "base_id": "0x40",
            "counts_per_force": 1000,
            "counts_per_torque": 1000,
            **common,
        },
        None,
    )
    b = factories.make_netcanoem(
        {"driver": "netcanoem", "base_id": 5, "bias_on_start": True, "bias_samples": 8, **common},
        None,
    )
    try:
        assert a.read_wrench().fy == pytest.approx(-2.25, abs=2e-3)
        assert abs(b.read_wrench().fy) < 2e-3
    finally:
        for dev in (a, b, netft, oem):
            dev.close()
        for bus in buses:
            bus.shutdown()


def test_missing_python_can_is_config_error(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in [m for m in sys.modules if m.startswith("softgrip_lab.devices.loadcell.")]:
        if name.rsplit(".", 1)[1] in {"netft_can", "canlink"}:
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "can", None)
    with pytest.raises(ConfigError, match=r"needs python-can: pip install 'softgrip-lab\[lab\]'"):
        factories.make_netft_can(
            {
                "driver": "netft_can",
                "channel": "x",
                "base_id": 1,
                "counts_per_force": 1,
                "counts_per_torque": 1,
            },
            None,
        )
