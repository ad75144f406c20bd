"""The ``valves: board`` rig-file driver: spec keys, their checks, and the registered factory.

A rig file selects the valve board with::

    devices:
      valves: {driver: board, port: /dev/ttyACM0, watchdog_ms: 300}

The driver module (and pyserial) load only when a rig actually uses the board.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.core.names import did_you_mean
from softgrip_lab.devices.driver_registry import DriverEnv, register_driver
from softgrip_lab.devices.valveboard.protocol import WATCHDOG_MS_MAX, WATCHDOG_MS_MIN

if TYPE_CHECKING:
    from softgrip_lab.devices.valveboard.driver import ValveBoard

SPEC_DEFAULTS: dict[str, int | str | None] = {
    "port": None,
    "baud": 115200,
    "timeout_ms": 50,
    "retries": 3,
    "heartbeat_ms": 100,
    "watchdog_ms": 300,
    "ready_timeout_ms": 3000,
}
_CHANNEL_RE = re.compile(r"[A-Za-z][A-Za-z0-9]{0,7}")


def check_settings(
    baud: int,
    channels: Sequence[str],
    timeout_s: float,
    retries: int,
    ready_timeout_s: float,
    heartbeat_s: float,
    watchdog_ms: int,
) -> None:
    """ConfigError listing every bad driver setting."""
    bad = []
    if baud <= 0:
        bad.append(f"baud must be positive, got {baud}")
    if (
        not channels
        or len(set(channels)) != len(channels)
        or not all(_CHANNEL_RE.fullmatch(str(c)) for c in channels)
    ):
        bad.append(f"channels must be distinct names like F1, got {list(channels)}")
    if timeout_s <= 0 or ready_timeout_s <= 0:
        bad.append("timeouts must be positive")
    if retries < 0:
        bad.append(f"retries must be >= 0, got {retries}")
    if not WATCHDOG_MS_MIN <= watchdog_ms <= WATCHDOG_MS_MAX:
        bad.append(
            f"watchdog_ms must be in {WATCHDOG_MS_MIN}..{WATCHDOG_MS_MAX}, got {watchdog_ms}"
        )
    elif not 0 < heartbeat_s * 1000 <= watchdog_ms / 2:  # one lost heartbeat must not trip it
        bad.append(
            f"the heartbeat ({heartbeat_s * 1000:g} ms) must be at most half the "
            f"watchdog ({watchdog_ms} ms)"
        )
    if bad:
        raise ConfigError("valve board: " + "; ".join(bad))


def _number(spec: dict[str, Any], key: str) -> int:
    """An integer spec value (a whole float like 50.0 is accepted)."""
    value = spec.get(key, SPEC_DEFAULTS[key])
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value):
        raise ConfigError(f"devices.valves (board): {key} must be a whole number, got {value!r}")
    return int(value)


def options_from_spec(spec: dict[str, Any]) -> dict[str, Any]:
    """ValveBoard's keyword arguments from a rig file's ``devices.valves`` entry."""
    for key in spec:
        if key != "driver" and key not in SPEC_DEFAULTS:
            hint = did_you_mean(key, SPEC_DEFAULTS) or f"; known keys: {', '.join(SPEC_DEFAULTS)}"
            raise ConfigError(f"devices.valves (board): unknown key '{key}'{hint}")
    port = spec.get("port")
    if not isinstance(port, str) or not port:
        raise ConfigError(
            "devices.valves (board): 'port' is required, e.g. /dev/ttyACM0 or socket://HOST:PORT"
        )
    return {
        "port": port,
        "baud": _number(spec, "baud"),
        "timeout_s": _number(spec, "timeout_ms") / 1000,
        "retries": _number(spec, "retries"),
        "heartbeat_s": _number(spec, "heartbeat_ms") / 1000,
        "watchdog_ms": _number(spec, "watchdog_ms"),
        "ready_timeout_s": _number(spec, "ready_timeout_ms") / 1000,
    }


@register_driver("valves", "board")
def make_valve_board(spec: dict[str, Any], env: DriverEnv) -> ValveBoard:
    """The softgrip valve board on a serial port (see docs/valve-board-protocol.md)."""
    options = options_from_spec(spec)
    from softgrip_lab.devices.valveboard.driver import ValveBoard

    return ValveBoard(**options)
