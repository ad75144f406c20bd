"""The engine's closed loop against an independent computation (python-control + scipy)."""

from __future__ import annotations

import control as ct
import numpy as np
import pandas as pd
from numpy.testing import assert_allclose
from scipy import signal

from softgrip_lab.control import PAPER_A, PAPER_B
from softgrip_lab.rig.rigfile import load_rig_text

# The noise-free twin with F1's valve dead zone at the controller's 20 % bias (the twin's own
# valve sits at 20.5 %): then the unsaturated tracking loop is the paper's linear one exactly.
LINEAR_RIG = """
name: linear
sim:
  force_noise_N: 0
  stiffness_jitter_sigma: 0
  fingers:
    F1: {bending_noise_deg: 0, dead_zone_pct: 20}
    F2: {bending_noise_deg: 0}
"""

FREE_RAMP = """
name: free_ramp
steps:
  - kind: ramp
    finger: F1
    slope_deg_s: 2
    detect_contact: false
  - kind: wait
    duration_s: 20
"""


def _closed_loops(Ts: float) -> tuple[ct.TransferFunction, ct.TransferFunction]:
    """T(z) = y/r and S_u(z) = u/r of the tracking loop with the paper's model and gains."""
    G = ct.tf(PAPER_B, PAPER_A, Ts)
    Dt = ct.tf([0.066, -0.066 * 0.97], [1, -2, 1], Ts)
    return ct.feedback(Dt * G, 1), ct.feedback(Dt, G)


def _dlsim(sys: ct.TransferFunction, r: np.ndarray) -> np.ndarray:
    num, den = np.ravel(sys.num[0][0]), np.ravel(sys.den[0][0])
    _, y = signal.dlsim((num, den, sys.dt), r)
    return y.ravel()


def test_free_finger_ramp_matches_dlsim_of_the_closed_loop(run_text) -> None:
    rig = load_rig_text(LINEAR_RIG, "linear.yaml")
    run = run_text(FREE_RAMP, rig)
    s = pd.read_csv(run.dir / "trials" / "000" / "samples.csv")
    Ts = rig.Ts_s
    k = np.arange(len(s))
    r = np.where(k >= 1, 2.0 * Ts * k, 0.0)  # the ramp starts after tick 0's sample
    T, Su = _closed_loops(Ts)
    assert_allclose(s["F1_y_deg"], _dlsim(T, r), rtol=0, atol=1e-9)
    assert s["F1_duty_pct"][0] == 0.0  # idle until the ramp step has run
    assert_allclose(s["F1_duty_pct"][1:], 20.0 + _dlsim(Su, r)[1:], rtol=0, atol=1e-9)
    assert_allclose(s["F1_ref_deg"][1:], r[1:], atol=1e-12)


def test_free_finger_has_no_force_and_f2_stays_idle(run_text, exact_rig) -> None:
    s = pd.read_csv(run_text(FREE_RAMP, exact_rig).dir / "trials" / "000" / "samples.csv")
    assert (s["F_N"] == 0).all()
    assert set(s["F2_mode"]) == {"idle"} and (s["F2_duty_pct"] == 0).all()
    assert (s["F1_contact"] == 0).all()
