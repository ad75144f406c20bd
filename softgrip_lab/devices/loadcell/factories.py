"""Registry entries for the ATI load-cell drivers: ``netft_can``, ``netcanoem``, ``netft_udp``.

Each factory checks the rig file's settings (unknown keys, types, ranges) and raises
:class:`ConfigError` naming the key. The driver modules are imported only when a factory runs,
so registering them needs neither python-can nor a network. Settings: ``docs/load-cell.md``.
"""

from __future__ import annotations

import difflib
import importlib
import time
from collections.abc import Callable
from typing import Any

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.devices.driver_registry import DriverEnv, register_driver

_COMMON = {
    "driver": None,
    "max_age_s": 0.05,
    "range_N": None,
    "range_Nm": None,
    "bias_on_start": False,
    "startup_timeout_s": 1.0,
}
_CAN = {
    "channel": ...,
    "interface": "socketcan",
    "bitrate": 1_000_000,
    "base_id": ...,
    "rate_hz": 500.0,
}
_COUNTS = {"counts_per_force": ..., "counts_per_torque": ...}
KEYS: dict[str, dict[str, Any]] = {
    "netft_can": {**_COMMON, **_CAN, **_COUNTS},
    "netcanoem": {**_COMMON, **_CAN, "calibration": None, "bias_samples": 32},
    "netft_udp": {**_COMMON, "host": ..., "port": 49152, **_COUNTS},
}
"""Every setting per driver and its default (``...``: required)."""


class Spec:
    """A device entry's settings with typed, located access."""

    def __init__(self, spec: dict[str, Any], driver: str) -> None:
        self.where = f"devices.loadcell ({driver})"
        self.keys = KEYS[driver]
        for key in spec:
            if key not in self.keys:
                close = difflib.get_close_matches(key, list(self.keys), n=1)
                hint = (
                    f"; did you mean '{close[0]}'?" if close else f"; known: {', '.join(self.keys)}"
                )
                raise ConfigError(f"{self.where}: unknown setting '{key}'{hint}")
        self.values = {k: spec.get(k, d) for k, d in self.keys.items()}
        for key, value in self.values.items():
            if value is ...:
                raise ConfigError(f"{self.where}: setting '{key}' is required")

    def text(self, key: str) -> str:
        """A non-empty string setting."""
        value = self.values[key]
        if not isinstance(value, str) or not value:
            raise ConfigError(f"{self.where}: '{key}' must be a non-empty string, not {value!r}")
        return value

    def integer(self, key: str, low: int, high: int) -> int:
        """An integer setting in ``[low, high]`` (strings like "0x100" accepted)."""
        value = self.values[key]
        try:
            number = int(value, 0) if isinstance(value, str) else value
        except ValueError:
            number = None
        if isinstance(number, bool) or not isinstance(number, int) or not low <= number <= high:
            raise ConfigError(
                f"{self.where}: '{key}' must be an integer in {low}..{high}, not {value!r}"
            )
        return number

    def positive(self, key: str) -> float:
        """A number > 0."""
        value = self.values[key]
        if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
            raise ConfigError(f"{self.where}: '{key}' must be a number > 0, not {value!r}")
        return float(value)

    def flag(self, key: str) -> bool:
        """A true/false setting."""
        value = self.values[key]
        if not isinstance(value, bool):
            raise ConfigError(f"{self.where}: '{key}' must be true or false, not {value!r}")
        return value

    def triple(self, key: str) -> tuple[float | None, float | None, float | None]:
        """A rated range: none, one number for three axes, or a list of three numbers."""
        value = self.values[key]
        if value is None:
            return (None, None, None)
        items = value if isinstance(value, list) else [value] * 3
        if len(items) != 3 or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and v > 0 for v in items
        ):
            raise ConfigError(
                f"{self.where}: '{key}' must be a number > 0 or a list of three, not {value!r}"
            )
        return tuple(float(v) for v in items)  # type: ignore[return-value]


def _trial_clock_of(env: DriverEnv | None) -> Callable[[], float] | None:
    """The engine's clock: forces.csv times its samples on it. Never the clock staleness is
    judged on (``time.monotonic``): the trial clock restarts at 0 when the trial starts."""
    clock = getattr(env, "clock", None)
    return None if clock is None else clock.now


def _common(s: Spec, env: DriverEnv | None) -> dict[str, Any]:
    return {
        "max_age_s": s.positive("max_age_s"),
        "clock": time.monotonic,
        "trial_clock": _trial_clock_of(env),
        "ranges": s.triple("range_N") + s.triple("range_Nm"),
        "startup_timeout_s": s.positive("startup_timeout_s"),
    }


def _can(s: Spec) -> dict[str, Any]:
    return {
        "channel": s.text("channel"),
        "interface": s.text("interface"),
        "bitrate": s.integer("bitrate", 10_000, 1_000_000),
        "rate_hz": s.positive("rate_hz"),
    }


def _counts(s: Spec) -> dict[str, Any]:
    return {
        "counts_per_force": s.positive("counts_per_force"),
        "counts_per_torque": s.positive("counts_per_torque"),
    }


def _driver_class(module: str, name: str, driver: str) -> Any:
    """Import a driver module on first use; python-can missing is a configuration problem."""
    try:
        return getattr(importlib.import_module(f"softgrip_lab.devices.loadcell.{module}"), name)
    except ImportError as exc:
        if exc.name != "can":
            raise
        raise ConfigError(
            f"devices.loadcell: driver '{driver}' needs python-can: pip install 'softgrip-lab[lab]'"
        ) from exc


def _finish(device: Any, bias: bool, n_samples: int = 32) -> Any:
    """Bias at start when asked (the device is closed if that fails)."""
    if bias:
        try:
            device.bias(n_samples=n_samples)
        except Exception:
            device.close()
            raise
    return device


@register_driver("loadcell", "netft_can")
def make_netft_can(spec: dict[str, Any], env: DriverEnv) -> Any:
    """ATI Net F/T polled over its CAN port (python-can)."""
    s = Spec(spec, "netft_can")
    settings = {
        "base_id": s.integer("base_id", 0, 0x7F9),
        **_can(s),
        **_counts(s),
        **_common(s, env),
    }
    bias = s.flag("bias_on_start")
    cls = _driver_class("netft_can", "NetFTCan", "netft_can")
    return _finish(cls(**settings), bias)


@register_driver("loadcell", "netcanoem")
def make_netcanoem(spec: dict[str, Any], env: DriverEnv) -> Any:
    """ATI NETCANOEM transducer board over CAN (python-can); bias on the host."""
    s = Spec(spec, "netcanoem")
    calibration = None if s.values["calibration"] is None else s.integer("calibration", 0, 15)
    settings = {
        "base_id": s.integer("base_id", 0, 0x7F),
        "calibration": calibration,
        **_can(s),
        **_common(s, env),
    }
    bias, n_samples = s.flag("bias_on_start"), s.integer("bias_samples", 1, 10_000)
    cls = _driver_class("netcanoem", "NetCanOem", "netcanoem")
    return _finish(cls(**settings), bias, n_samples)


@register_driver("loadcell", "netft_udp")
def make_netft_udp(spec: dict[str, Any], env: DriverEnv) -> Any:
    """ATI Net F/T streaming RDT over UDP (Ethernet)."""
    s = Spec(spec, "netft_udp")
    settings = {
        "host": s.text("host"),
        "port": s.integer("port", 1, 65535),
        **_counts(s),
        **_common(s, env),
    }
    bias = s.flag("bias_on_start")
    cls = _driver_class("netft_udp", "NetFTUdp", "netft_udp")
    return _finish(cls(**settings), bias)
