"""softgrip-lab: declarative experiment protocols for a pneumatic two-finger soft gripper.

Notebook use::

    import softgrip_lab as sg
    run = sg.run_protocol("protocols/pullout_sweep.yaml", overrides={"mu": 2})
    run.summary            # one row per trial (pandas DataFrame)
    data = sg.load_run(run.dir)
    data.samples(0)        # the first trial's samples
"""

from __future__ import annotations

from typing import Any

from softgrip_lab.core.version import __version__

__all__ = ["__version__", "load_protocol", "load_run", "run_protocol"]


def __getattr__(name: str) -> Any:
    """Import the heavy parts (pandas, the engine) only when they are used."""
    if name == "run_protocol":
        from softgrip_lab.api import run_protocol

        return run_protocol
    if name == "load_run":
        from softgrip_lab.data.reader import load_run

        return load_run
    if name == "load_protocol":
        from softgrip_lab.protocol.loader import load_protocol

        return load_protocol
    raise AttributeError(f"module 'softgrip_lab' has no attribute {name!r}")
