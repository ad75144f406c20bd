"""The calibrated twin reproduces the paper's results: the six shipped protocols, in simulation.

Each protocol runs once per seed (module-scoped fixture) on the default rig
``protocols/rigs/sim.yaml``; every band is asserted for each of the seeds 0 to 4. The bands and the
paper's values are tabulated in docs/simulated-rig.md.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import softgrip_lab
from softgrip_lab.rig.rigfile import load_rig

PROTOCOLS = Path(__file__).resolve().parents[1] / "protocols"
NAMES = (
    "tracking_validation",
    "light_touch",
    "force_modulation",
    "single_finger_sweep",
    "asymmetric_grasp",
    "pullout_sweep",
)
SEEDS = (0, 1, 2, 3, 4)


@pytest.fixture(scope="module", params=SEEDS, ids=[f"seed{s}" for s in SEEDS])
def runs(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Every shipped protocol run once at this seed; protocol name -> Run."""
    seed = request.param
    out = tmp_path_factory.mktemp(f"bands_seed{seed}")
    done = {}
    for name in NAMES:
        run = softgrip_lab.run_protocol(PROTOCOLS / f"{name}.yaml", out=out / name, seed=seed)
        assert run.status == "completed", (name, run.manifest.reason)
        assert set(run.summary["status"]) == {"completed"}, name
        done[name] = run
    return done


@pytest.fixture(scope="module")
def sigma_N() -> float:
    """The default rig's load-cell noise (N per axis)."""
    rig, _ = load_rig(None, PROTOCOLS / "light_touch.yaml")
    return rig.sim.force_noise_N


def one(runs: dict, name: str) -> pd.Series:
    """The single summary row of a one-trial protocol."""
    summary = runs[name].summary
    assert len(summary) == 1
    return summary.iloc[0]


def by_mu(runs: dict, name: str, measure: str) -> pd.core.groupby.SeriesGroupBy:
    """A swept protocol's measure grouped by mu."""
    s = runs[name].summary
    return s.assign(**{measure: s[measure].astype(float), "mu": s["mu"].astype(float)}).groupby(
        "mu"
    )[measure]


def r_squared(x: np.ndarray, y: np.ndarray) -> float:
    """Coefficient of determination of the least-squares line through (x, y)."""
    fit = np.polyval(np.polyfit(x, y, 1), x)
    return 1.0 - float(((y - fit) ** 2).sum() / ((y - y.mean()) ** 2).sum())


def test_tracking_thresholds_match_the_papers(runs: dict) -> None:
    s = one(runs, "tracking_validation")
    f1, f2 = float(s["F1_error_p80_deg"]), float(s["F2_error_p80_deg"])
    assert f1 == pytest.approx(3.88, rel=0.05)  # the paper's e_tr (Fig. 3)
    assert f2 == pytest.approx(4.71, rel=0.05)
    assert f2 > 1.1 * f1  # F2 is the worse tracker, as in the paper (4.71 vs 3.88)
    assert float(s["F1_false_contact"]) == 0.0
    assert float(s["F2_false_contact"]) == 0.0


def test_light_touch_is_light(runs: dict) -> None:
    s = one(runs, "light_touch")
    assert float(s["F1_contact_force_N"]) < 0.05  # paper ~0.006 N
    assert float(s["grasp_force_N"]) < 0.1  # paper ~0.03 N


def test_force_modulation_signs(runs: dict, sigma_N: float) -> None:
    s = one(runs, "force_modulation")
    fx0, fx1, fx2 = (float(s[f"Fx_{w}_N"]) for w in ("before", "after_F1", "after_F2"))
    fy0, fy1, fy2 = (float(s[f"Fy_{w}_N"]) for w in ("before", "after_F1", "after_F2"))
    assert fy1 - fy0 > 5 * sigma_N  # F_Y rises after F1's contact...
    assert fy2 - fy1 > 5 * sigma_N  # ...and again after F2's
    assert abs(fx1 - fx0) > 5 * sigma_N  # F_X shifts after F1's contact
    assert abs(fx2) < abs(fx1)  # and drops back toward zero after F2's


def test_single_finger_force_is_linear_in_mu(runs: dict) -> None:
    g = by_mu(runs, "single_finger_sweep", "contact_force_N")
    means, stds = g.mean(), g.std()
    assert means[0.0] < 0.1  # paper: < ~0.1 N
    assert 0.18 <= means[5.0] <= 0.32  # paper: ~0.25 N
    assert np.all(np.diff(means.to_numpy()) > 0.0)
    s = runs["single_finger_sweep"].summary
    assert (
        r_squared(s["mu"].astype(float).to_numpy(), s["contact_force_N"].astype(float).to_numpy())
        >= 0.9
    )
    assert stds[5.0] > stds[0.0]  # the spread grows with mu


def test_asymmetric_grasp_moves_only_when_modulated(runs: dict) -> None:
    s = one(runs, "asymmetric_grasp")
    assert float(s["displacement_gentle_mm"]) < 1.0  # paper: no motion at mu = 0
    moved = float(np.hypot(float(s["displacement_x_mm"]), float(s["displacement_y_mm"])))
    assert 0.5 <= moved <= 20.0  # paper: about 1 cm at mu = 4
    # the direction, the settling and F2's error: tests/sim/test_twin_asymmetric.py (seeds 0-4)


def test_pull_out_peak_is_linear_in_mu_and_above_twice_the_single_finger(runs: dict) -> None:
    g = by_mu(runs, "pullout_sweep", "peak_pullout_N")
    means = g.mean()
    assert 0.15 <= means[0.0] <= 0.45  # paper ~0.3 N
    assert 0.9 <= means[5.0] <= 1.5  # paper ~1.2 N
    assert np.all(np.diff(means.to_numpy()) > 0.0)
    s = runs["pullout_sweep"].summary
    assert (
        r_squared(s["mu"].astype(float).to_numpy(), s["peak_pullout_N"].astype(float).to_numpy())
        >= 0.9
    )
    single = by_mu(runs, "single_finger_sweep", "contact_force_N").mean()
    for mu, peak in means.items():
        assert peak > 2.0 * single[mu], mu


def test_the_cylinder_really_comes_out(runs: dict, sigma_N: float) -> None:
    """In every pull-out trial the force peaks during the pull and ends at the noise floor."""
    run = runs["pullout_sweep"]
    data = softgrip_lab.load_run(run.dir)
    for i in range(len(run.summary)):
        starts = [e for e in data.events(i) if e.get("event") == "step_start"]
        pull = next(e["index"] for e in starts if e.get("id") == "pull")
        samples = data.samples(i)
        f = samples.loc[samples["step"] == pull, "F_N"].to_numpy()
        peak = int(np.argmax(f))
        assert 0 < peak < len(f) - 5, i  # a real peak, well before the end of the travel
        assert np.all(f[-5:] < 6 * sigma_N), i  # nothing holds the cylinder any more
