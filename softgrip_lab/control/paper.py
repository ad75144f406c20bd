"""The paper's identified finger, written once: ARX plant, dead zone, sample time, thresholds.

The rig file's default model (``softgrip_lab.rig.rigfile.PAPER_MODEL``), the twin's default
plant (``softgrip_lab.sim.params.SimFingerParams``) and the report's default contact thresholds
(``softgrip_lab.report.stats.DEFAULT_E_TR_DEG``) all read these; docs/control-law.md derives them.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from softgrip_lab.core.names import FingerName

PAPER_A: tuple[float, float, float] = (1.0, -0.7655, 0.03624)
"""A(z) = z^2 - 0.7655 z + 0.03624 (eq. 2), descending powers, per control sample."""
PAPER_B: tuple[float, float] = (0.04074, 0.3601)
"""B(z) = 0.04074 z + 0.3601 (deg/%), from the duty above the dead zone to the bending."""
PAPER_DEAD_ZONE_PCT: float = 20.0
"""The valve's dead zone (%): duty below it does not inflate (Sec. III)."""
PAPER_TS_S: float = 0.1
"""The period the model is labelled with (s): identified at 0.01 s, designed with at 0.1 s."""
PAPER_E_TR_DEG: Mapping[FingerName, float] = MappingProxyType({"F1": 3.88, "F2": 4.71})
"""Contact thresholds (deg): the 80th percentile of |e_t| in free triangular tracking (Fig. 3)."""
