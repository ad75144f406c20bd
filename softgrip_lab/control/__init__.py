"""Pure, I/O-free control: transfer functions, references and the per-finger state machine.

``PAPER_A``/``PAPER_B`` are the paper's identified ARX plant G = B/A from duty above the dead
zone (%) to bending (deg), coefficients per control sample, descending powers of z
(defined in :mod:`softgrip_lab.control.paper`).
"""

from __future__ import annotations

from softgrip_lab.control.finger import (
    FingerController,
    FingerOutput,
    Mode,
    force_controller,
    tracking_controller,
)
from softgrip_lab.control.paper import PAPER_A, PAPER_B
from softgrip_lab.control.references import Hold, Ramp, Reference, Triangle
from softgrip_lab.control.settings import ControllerGains, FingerSettings
from softgrip_lab.control.tf import DiscreteTF

__all__ = [
    "PAPER_A",
    "PAPER_B",
    "ControllerGains",
    "DiscreteTF",
    "FingerController",
    "FingerOutput",
    "FingerSettings",
    "Hold",
    "Mode",
    "Ramp",
    "Reference",
    "Triangle",
    "force_controller",
    "tracking_controller",
]
