"""The asymmetric grasp of a free cylinder (paper Fig. 8) on the default twin, seeds 0 to 4.

The paper's cylinder moves from (-1.25, -15) cm to (-1.3, -14) cm in its frame: about
(+0.5, -10) mm in the rig frame (+X toward F1, +Y toward the fingertips). The bands (issue 16):
|dx| <= 2 mm, dy in [-15, -5] mm, the object still (< 0.1 mm/s) over the last 2 s of the hold,
F2's force error settled (std < 1 deg) over its last 5 s, and no motion in the gentle phase.
docs/simulated-rig.md (section 9) tabulates the twin's values.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

import softgrip_lab

PROTOCOL = Path(__file__).resolve().parents[2] / "protocols" / "asymmetric_grasp.yaml"
SEEDS = (0, 1, 2, 3, 4)
TODAY = "the twin today, seeds 0-4 (docs/simulated-rig.md section 9): "
DRIFT_WINDOW_S = 2.0  # the protocol's drift_x/y_mm span the last 2 s of the hold


@pytest.fixture(scope="module", params=SEEDS, ids=[f"seed{s}" for s in SEEDS])
def result(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> pd.Series:
    """The single trial's summary row of the asymmetric grasp at this seed."""
    seed = request.param
    run = softgrip_lab.run_protocol(
        PROTOCOL, out=tmp_path_factory.mktemp(f"asym_seed{seed}") / "run", seed=seed
    )
    assert run.status == "completed", run.manifest.reason
    assert len(run.summary) == 1 and run.summary["status"].iloc[0] == "completed"
    return run.summary.iloc[0]


def test_the_gentle_grasp_does_not_move_the_object(result: pd.Series) -> None:
    assert float(result["displacement_gentle_mm"]) < 1.0  # paper: no motion at mu = 0


@pytest.mark.xfail(reason=TODAY + "dy -3.64 -4.37 -5.62 -3.54 -3.53 mm")
def test_the_modulated_object_moves_toward_the_bases(result: pd.Series) -> None:
    dy = float(result["displacement_y_mm"])
    assert -15.0 <= dy <= -5.0, dy  # paper: about -10 mm


@pytest.mark.xfail(reason=TODAY + "dx +7.37 +7.63 +8.25 +7.25 +7.30 mm")
def test_the_modulated_object_barely_moves_sideways(result: pd.Series) -> None:
    dx = float(result["displacement_x_mm"])
    assert abs(dx) <= 2.0, dx  # paper: about +0.5 mm


@pytest.mark.xfail(reason=TODAY + "0.43 0.11 0.16 0.22 0.27 mm/s over the last 2 s")
def test_the_object_is_still_at_the_end_of_the_hold(result: pd.Series) -> None:
    travel = math.hypot(float(result["drift_x_mm"]), float(result["drift_y_mm"]))
    assert travel / DRIFT_WINDOW_S < 0.1, travel / DRIFT_WINDOW_S  # mm/s


@pytest.mark.xfail(reason=TODAY + "F2 error std 5.03 2.35 2.39 3.79 4.30 deg over the last 5 s")
def test_F2_settles_after_the_change_to_mu_4(result: pd.Series) -> None:
    std = float(result["F2_error_std_deg"])
    assert std < 1.0, std
