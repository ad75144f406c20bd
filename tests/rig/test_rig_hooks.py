"""Hooks into the rig's assembly are arguments: each build sees the hooks it is handed, and
only those (no registry outlives a run)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pytest

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.rig.assembly import RigHooks, build_rig
from softgrip_lab.rig.fault_injection import FaultTarget, arm_faults
from softgrip_lab.rig.fault_schedule import parse_fault_spec
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.sim.world import SimWorld


def test_a_world_hook_sees_the_world_of_the_build_it_was_handed_to() -> None:
    seen: list[SimWorld] = []
    rig = build_rig(RigFile(), None, seed=0, hooks=RigHooks(world=(seen.append,)))
    rig.close()
    assert seen == [rig.world] and rig.world is not None
    build_rig(RigFile(), None, seed=0).close()  # a build without it
    assert seen == [rig.world]


def test_hooks_add_up_in_order() -> None:
    calls: list[str] = []
    a = RigHooks(world=(lambda w: calls.append("a"),))
    b = RigHooks(world=(lambda w: calls.append("b"),))
    assert not RigHooks() and a + b
    build_rig(RigFile(), None, seed=0, hooks=a + b).close()
    assert calls == ["a", "b"]


class _Emulator:
    """A fault target behind a device that takes no faults itself."""

    def __init__(self) -> None:
        self.started: list[str] = []

    def start_fault(self, fault: str, finger: str | None) -> None:
        self.started.append(fault)

    def end_fault(self, fault: str) -> None:
        pass


def test_a_fault_resolver_handed_in_finds_the_emulator_behind_a_real_driver() -> None:
    emulator = _Emulator()
    fault = parse_fault_spec("valves:timeout@0")
    specs: Mapping[str, Mapping[str, Any]] = {"valves": {"driver": "board", "port": "x"}}

    def resolver(role: str, spec: Mapping[str, Any]) -> FaultTarget | None:
        return emulator if role == "valves" and spec.get("port") == "x" else None

    with pytest.raises(ConfigError, match="cannot take injected faults"):
        arm_faults([fault], 0, {"valves": object()}, specs)
    injector = arm_faults([fault], 0, {"valves": object()}, specs, (resolver,))
    assert injector is not None
    injector.update(0.0)
    assert emulator.started == ["timeout"]
