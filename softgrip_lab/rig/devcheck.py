"""``sglab devices check``: open each configured device, read it once, vent, report."""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass
from typing import Any

from softgrip_lab.core.clock import RealTimeClock, SimClock
from softgrip_lab.core.errors import SglabError
from softgrip_lab.devices.driver_registry import ROLES
from softgrip_lab.rig.assembly import RigEnv, _make, scene_of
from softgrip_lab.rig.rigfile import RigFile


@dataclass(frozen=True)
class DeviceCheck:
    """One device's check: what answered, how fast, or why not."""

    role: str
    driver: str
    ok: bool
    detail: str
    latency_ms: float


def _bending(device: Any) -> str:
    """Each finger's bending; a camera's from its first frame, waited for (DeviceError if none
    comes within ``max_age_s`` plus the open time), never "ok" before a frame was seen."""
    snapshot = getattr(device, "snapshot", None)
    if snapshot is None:
        values, reasons = device.read_bending(), {}
    else:
        _, m = snapshot(float(getattr(device, "first_frame_timeout_s", 0.0)))
        values, reasons = m.bending(), m.reasons()
    return ", ".join(
        f"{f} {f'{v:.1f} deg' if v is not None else '-'}"
        + (f" ({reasons[f]})" if v is None and reasons.get(f) else "")
        for f, v in values.items()
    )


def _probe(role: str, device: Any) -> str:
    """One read (or, for the valves, a vent) and a short description of the answer."""
    if role == "bending":
        return _bending(device)
    if role == "valves":
        device.vent()
        return "vented"
    if role == "loadcell":
        w = device.read_wrench()
        return f"F = ({w.fx:.3f}, {w.fy:.3f}, {w.fz:.3f}) N"
    x, y, z = device.position_mm()
    return f"at ({x:.1f}, {y:.1f}, {z:.1f}) mm"


def check_role(role: str, rig: RigFile, env: RigEnv) -> DeviceCheck:
    """Open, probe and close one device, timing the probe."""
    spec = getattr(rig.devices, role)
    device = None
    try:
        device = _make(role, spec, env)
        t0 = time.perf_counter()
        detail = _probe(role, device)
        latency = (time.perf_counter() - t0) * 1e3
        return DeviceCheck(role, spec.driver, True, detail, latency)
    except (SglabError, OSError) as exc:
        return DeviceCheck(role, spec.driver, False, str(exc), float("nan"))
    finally:
        if device is not None:
            with contextlib.suppress(Exception):
                device.close()


def check_devices(rig: RigFile) -> list[DeviceCheck]:
    """Check every device role of a rig, valves last so they end vented."""
    clock = SimClock() if rig.simulated else RealTimeClock()
    env = RigEnv(rig, clock, 0, scene_of(None))
    order = [r for r in ROLES if r != "valves"] + ["valves"]
    return [check_role(role, rig, env) for role in order]
