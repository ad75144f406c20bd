"""What the twin's driver factories need of the env the rig assembly hands them."""

from __future__ import annotations

from typing import Protocol

from softgrip_lab.devices.driver_registry import DriverEnv
from softgrip_lab.sim.params import SimParams
from softgrip_lab.sim.world import Scene, SimWorld


class SimRig(Protocol):
    """The part of the rig file the twin reads."""

    @property
    def sim(self) -> SimParams:
        """The twin's parameters."""
        ...

    @property
    def Ts_s(self) -> float:  # noqa: N802 - the rig file's name for it
        """Sampling period (s)."""
        ...


class SimEnv(DriverEnv, Protocol):
    """A :class:`DriverEnv` with the rig, the scene and the trial's simulated world
    (``rig.assembly.RigEnv`` is one)."""

    @property
    def rig(self) -> SimRig:
        """The rig file."""
        ...

    @property
    def scene(self) -> Scene:
        """The object the trial grasps."""
        ...

    @property
    def has_world(self) -> bool:
        """True once a simulated device has created the world."""
        ...

    def world(self) -> SimWorld:
        """The trial's simulated world, created on first use."""
        ...
