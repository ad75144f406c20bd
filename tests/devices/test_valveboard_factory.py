"""The ``valves: board`` rig-file driver: spec keys, their checks, and a rig built around it."""

from __future__ import annotations

import pytest

import softgrip_lab.devices.valveboard  # noqa: F401  (registers the driver, as builtin.py will)
from softgrip_lab.core.errors import ConfigError, VentFailed
from softgrip_lab.devices.driver_registry import drivers
from softgrip_lab.devices.valveboard.factory import check_settings, options_from_spec


def test_the_board_driver_is_registered_for_the_valves_role():
    assert ("valves", "board") in drivers()


def test_spec_keys_become_driver_arguments_with_defaults():
    assert options_from_spec({"driver": "board", "port": "/dev/ttyACM0"}) == {
        "port": "/dev/ttyACM0",
        "baud": 115200,
        "timeout_s": 0.05,
        "retries": 3,
        "heartbeat_s": 0.1,
        "watchdog_ms": 300,
        "ready_timeout_s": 3.0,
    }
    opts = options_from_spec(
        {
            "driver": "board",
            "port": "socket://10.0.0.2:4000",
            "baud": 57600,
            "timeout_ms": 80,
            "retries": 5,
            "heartbeat_ms": 150,
            "watchdog_ms": 500.0,
            "ready_timeout_ms": 6000,
        }
    )
    assert (
        opts["baud"],
        opts["timeout_s"],
        opts["retries"],
        opts["heartbeat_s"],
        opts["watchdog_ms"],
        opts["ready_timeout_s"],
    ) == (57600, 0.08, 5, 0.15, 500, 6.0)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ({}, "'port' is required"),
        ({"port": ""}, "'port' is required"),
        ({"port": 3}, "'port' is required"),
        ({"port": "p", "timeout": 50}, "unknown key 'timeout'; did you mean 'timeout_ms'?"),
        ({"port": "p", "colour": 1}, "known keys: port, baud"),
        ({"port": "p", "retries": "3"}, "retries must be a whole number"),
        ({"port": "p", "retries": True}, "retries must be a whole number"),
        ({"port": "p", "timeout_ms": 12.5}, "timeout_ms must be a whole number"),
    ],
)
def test_bad_specs_are_config_errors(spec, message):
    with pytest.raises(ConfigError, match=message):
        options_from_spec({"driver": "board", **spec})


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"watchdog_ms": 20}, "watchdog_ms must be in 50..10000"),
        (
            {"heartbeat_s": 0.2},
            r"heartbeat \(200 ms\) must be at most half the watchdog \(300 ms\)",
        ),
        ({"retries": -1}, "retries must be >= 0"),
        ({"timeout_s": 0}, "timeouts must be positive"),
        ({"channels": ("F1", "F1")}, "channels must be distinct"),
        ({"baud": 0}, "baud must be positive"),
    ],
)
def test_bad_settings_are_config_errors(kwargs, message):
    settings = {
        "baud": 115200,
        "channels": ("F1", "F2"),
        "timeout_s": 0.05,
        "retries": 3,
        "ready_timeout_s": 3.0,
        "heartbeat_s": 0.1,
        "watchdog_ms": 300,
        **kwargs,
    }
    with pytest.raises(ConfigError, match=message):
        check_settings(**settings)


def test_settings_are_checked_before_any_port_is_opened():
    factory = drivers()[("valves", "board")]
    with pytest.raises(ConfigError, match="heartbeat"):
        factory({"driver": "board", "port": "/nonexistent", "heartbeat_ms": 200}, None)


def test_a_rig_built_with_the_board_vents_it_and_reports_a_dead_link_as_vent_failed():
    pytest.importorskip("serial", reason="the valve board driver needs pyserial")
    from softgrip_lab.devices.valveboard.driver import ValveBoard
    from softgrip_lab.rig.assembly import build_rig
    from softgrip_lab.rig.rigfile import load_rig_text
    from softgrip_lab.testing.valveboard.emulator import BoardEmulator

    with BoardEmulator.tcp() as emulator:
        rig_text = (
            f"devices:\n  valves: {{driver: board, port: '{emulator.url}', timeout_ms: 200}}\n"
        )
        rig = build_rig(load_rig_text(rig_text, "board.yaml"), None, seed=0)
        assert isinstance(rig.valves, ValveBoard)
        rig.valves.set_duty({"F1": 30.0})
        rig.safe_state()
        assert emulator.duties() == {"F1": 0.0, "F2": 0.0}
        rig.valves.set_duty({"F1": 30.0})
        emulator.disconnect()
        with pytest.raises(VentFailed, match="cannot vent|link lost"):
            rig.close()  # vents (the link is dead), then releases every device anyway
