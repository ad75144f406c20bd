"""The built-in drivers: the hardware ones here, and the twin's in :mod:`softgrip_lab.sim`.

The twin sits a layer above ``devices`` (its devices reuse the drivers' stream and fault code),
so its drivers are named here by module, the way an entry point names a plug-in, and imported
when the registry first loads.
"""

from __future__ import annotations

# Hardware drivers register themselves on import; their libraries are imported lazily.
# OpenCV comes with the [lab] extra: the camera drivers import it when built, and say how to get it
from softgrip_lab.devices import camera as _camera  # noqa: F401
from softgrip_lab.devices import franka as _franka  # noqa: F401
from softgrip_lab.devices import loadcell as _loadcell  # noqa: F401
from softgrip_lab.devices import valveboard as _valveboard  # noqa: F401

SIM_DRIVER_MODULES: tuple[str, ...] = (
    "softgrip_lab.sim.drivers",
    "softgrip_lab.sim.rendered_camera",
)
