"""ARX identification: excitation sequences, least-squares fit, free-run simulation, fit percent."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from scipy import signal

from softgrip_lab.control import PAPER_A, PAPER_B
from softgrip_lab.control.arx import (
    ArxModel,
    arx_regressors,
    fit_arx,
    fit_percent,
    mls,
    prbs,
    remove_dead_zone,
    split,
)
from softgrip_lab.sim.params import SimFingerParams
from softgrip_lab.sim.plant import ArxPlant

THETA = np.array([*PAPER_A[1:], *PAPER_B])  # a1, a2, b1, b2
PAPER = ArxModel.from_polynomials(PAPER_A, PAPER_B, Ts_s=0.1, dead_zone_pct=20.0)


def _theta(m: ArxModel) -> np.ndarray:
    return np.array([*m.a[1:], *m.b])


def _duty(n: int, seed: int = 1, levels: tuple[float, ...] = (25.0, 75.0)) -> np.ndarray:
    """Identification duty: 3-sample bits (the plant's slow time constant is ~3 samples)."""
    return prbs(n, 3, levels, seed)


def _equation_noise_data(u_eff: np.ndarray, sigma: float, seed: int) -> np.ndarray:
    """y from A y = B u + e with white e: the noise model ARX assumes."""
    e = np.random.default_rng(seed).normal(0.0, sigma, len(u_eff))
    _, a1, a2 = PAPER_A
    b1, b2 = PAPER_B
    y = np.zeros(len(u_eff))
    for k in range(2, len(y)):
        y[k] = -a1 * y[k - 1] - a2 * y[k - 2] + b1 * u_eff[k - 1] + b2 * u_eff[k - 2] + e[k]
    return y


# -- excitation -----------------------------------------------------------------------------


def test_prbs_is_seeded_held_and_on_its_levels() -> None:
    u = prbs(1000, 4, (30.0, 70.0), seed=7)
    assert u.shape == (1000,)
    np.testing.assert_array_equal(u, prbs(1000, 4, (30.0, 70.0), seed=7))
    assert not np.array_equal(u, prbs(1000, 4, (30.0, 70.0), seed=8))
    assert set(np.unique(u)) == {30.0, 70.0}
    bits = u.reshape(-1, 4)
    assert np.all(bits == bits[:, :1])  # held for bit_samples samples
    assert 0.4 < np.mean(u == 70.0) < 0.6


def test_prbs_multilevel_uses_every_level_and_truncates() -> None:
    u = prbs(1001, 3, (20.0, 40.0, 60.0, 80.0), seed=0)
    assert len(u) == 1001
    assert set(np.unique(u)) == {20.0, 40.0, 60.0, 80.0}


@pytest.mark.parametrize(
    "kwargs",
    [
        {"n": 10, "bit_samples": 0, "levels": (0, 1)},
        {"n": 10, "bit_samples": 2, "levels": (5,)},
        {"n": -1, "bit_samples": 2, "levels": (0, 1)},
    ],
)
def test_prbs_rejects_bad_arguments(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        prbs(seed=0, **kwargs)


@pytest.mark.parametrize("order", range(2, 12))
def test_mls_is_maximal_length(order: int) -> None:
    s = mls(order)
    n = 2**order - 1
    assert s.shape == (n,) and s.sum() == 2 ** (order - 1)
    windows = {tuple(np.roll(s, -k)[:order]) for k in range(n)}
    assert len(windows) == n  # every non-zero state visited once: the period is maximal
    x = 1.0 - 2.0 * s  # +-1: the circular autocorrelation of an m-sequence is -1 off lag 0
    acf = [float(np.dot(x, np.roll(x, k))) for k in range(1, n)]
    np.testing.assert_allclose(acf, -1.0)


def test_mls_rejects_unknown_order() -> None:
    with pytest.raises(ValueError, match="order"):
        mls(40)


# -- fit ------------------------------------------------------------------------------------


def test_noise_free_fit_recovers_paper_coefficients() -> None:
    u = _duty(3000)
    m = fit_arx(u, PAPER.simulate(u), dead_zone=20.0)
    assert (m.na, m.nb, m.nk) == (2, 2, 1) and m.a[0] == 1.0
    np.testing.assert_allclose(_theta(m), THETA, rtol=0, atol=1e-9)


def test_fit_recovers_the_twins_plant() -> None:
    """The twin's plant (softgrip_lab.sim) follows the same convention: logged y[k], d[k]."""
    p = SimFingerParams(a1=-0.9, a2=0.12, b1=0.1, b2=0.25, dead_zone_pct=18.0)
    plant, u = ArxPlant(p), _duty(2000, levels=(10.0, 40.0, 70.0))
    y = np.empty(len(u))
    for k, duty in enumerate(u):  # a tick reads y[k], then writes d[k] (as samples.csv logs)
        y[k] = plant.y
        plant.step(duty)
    m = fit_arx(u, y, dead_zone=18.0)
    np.testing.assert_allclose(_theta(m), [p.a1, p.a2, p.b1, p.b2], rtol=0, atol=1e-9)


def test_equation_noise_estimate_is_consistent() -> None:
    """With A y = B u + e the LS estimate is unbiased with covariance sigma^2 (Phi'Phi)^-1:
    each coefficient must lie within 4 standard errors (p ~ 6e-5 per coefficient)."""
    sigma, u = 0.5, _duty(20000, seed=3)
    u_eff = remove_dead_zone(u, 20.0)
    y = _equation_noise_data(u_eff, sigma, seed=4)
    m = fit_arx(u, y, dead_zone=20.0)
    phi, _ = arx_regressors(u_eff, y, 2, 2, 1)
    std_err = sigma * np.sqrt(np.diag(np.linalg.inv(phi.T @ phi)))
    assert np.all(np.abs(_theta(m) - THETA) < 4.0 * std_err)
    assert np.all(std_err < 0.01 * np.abs(THETA).max())  # and the test is a sharp one


def test_output_noise_bias_is_small_at_camera_snr() -> None:
    """Output (camera) noise makes equation-error ARX biased; at the twin's 0.5 deg noise on a
    ~20 deg bending signal, with 20000 samples (variance far below the bias), the model stays
    within 5 %: coefficient vector, DC gain and the dominant pole. The small a2 = 0.036 moves
    most in relative terms (the fast pole 0.05 is the least observable), so it gets an
    absolute bound instead."""
    u = _duty(20000, seed=5)
    y_true = PAPER.simulate(u)
    y = y_true + np.random.default_rng(6).normal(0.0, 0.5, len(u))
    m = fit_arx(u, y, dead_zone=20.0)
    assert y_true.std() > 15.0
    assert np.linalg.norm(_theta(m) - THETA) / np.linalg.norm(THETA) < 0.05
    assert abs(m.dc_gain / PAPER.dc_gain - 1.0) < 0.05
    assert abs(np.max(m.poles.real) / 0.7148 - 1.0) < 0.05
    assert abs(m.a[2] - PAPER_A[2]) < 0.01


def test_duty_inside_the_dead_zone_carries_no_information() -> None:
    levels = (5.0, 15.0, 45.0, 80.0)
    u = _duty(3000, seed=2, levels=levels)
    y = PAPER.simulate(u)
    u_other = np.where(u < 20.0, 19.0 - u / 2, u)  # changed only below the dead zone
    np.testing.assert_array_equal(PAPER.simulate(u_other), y)
    for duty in (u, u_other):
        np.testing.assert_allclose(_theta(fit_arx(duty, y, dead_zone=20.0)), THETA, atol=1e-9)
    ignored = fit_arx(u, y, dead_zone=0.0)  # fitting raw duty mistakes the dead zone for dynamics
    assert np.max(np.abs(_theta(ignored) - THETA)) > 0.01
    (ue, ye), (uv, yv) = split(u, y)
    assert fit_percent(fit_arx(ue, ye, dead_zone=0.0), uv, yv) < 99.0


def test_duty_never_above_the_dead_zone_is_refused() -> None:
    u = _duty(500, levels=(0.0, 19.0))
    with pytest.raises(ValueError, match="dead zone"):
        fit_arx(u, np.zeros(len(u)), dead_zone=20.0)


def test_fit_refuses_mismatched_or_short_data() -> None:
    with pytest.raises(ValueError, match="equal length"):
        fit_arx(np.zeros(10), np.zeros(9))
    with pytest.raises(ValueError, match="too few"):
        fit_arx(np.ones(4), np.ones(4))


def test_general_orders_and_delay_are_recovered() -> None:
    truth = ArxModel(a=(1.0, -1.2, 0.5, -0.1), b=(0.3, 0.2), nk=2, na=3, nb=2, Ts_s=0.05)
    u = prbs(4000, 2, (0.0, 1.0, 2.0), seed=9)
    m = fit_arx(u, truth.simulate(u), na=3, nb=2, nk=2, Ts_s=0.05)
    np.testing.assert_allclose(m.a, truth.a, atol=1e-9)
    np.testing.assert_allclose(m.b, truth.b, atol=1e-9)
    np.testing.assert_allclose(m.num, [0.3, 0.2], atol=1e-9)  # G = (0.3 z + 0.2) / (z^3 ...)
    np.testing.assert_allclose(m.den, truth.a, atol=1e-9)


# -- the model --------------------------------------------------------------------------------


def test_paper_model_is_in_z_polynomial_form() -> None:
    assert PAPER.a == PAPER_A and PAPER.b == PAPER_B and PAPER.nk == 1
    np.testing.assert_allclose(PAPER.num, PAPER_B)
    np.testing.assert_allclose(PAPER.den, PAPER_A)


def test_poles_zeros_dc_gain_against_numpy_and_control() -> None:
    G = PAPER.tf()
    assert G.dt == 0.1
    np.testing.assert_allclose(np.sort(PAPER.poles), np.sort(np.roots(PAPER_A)))
    np.testing.assert_allclose(np.sort(PAPER.poles), np.sort(ct.poles(G)))
    np.testing.assert_allclose(PAPER.zeros, np.roots(PAPER_B))
    np.testing.assert_allclose(PAPER.zeros, ct.zeros(G))
    np.testing.assert_allclose(PAPER.dc_gain, ct.dcgain(G))
    np.testing.assert_allclose(np.sort(PAPER.poles), [0.0507, 0.7148], atol=5e-5)
    np.testing.assert_allclose(PAPER.zeros, [-8.839], atol=5e-4)
    assert PAPER.dc_gain == pytest.approx(1.4805, abs=5e-5)
    assert PAPER.tf(0.01).dt == 0.01


def test_simulate_is_a_free_run_from_rest() -> None:
    u = _duty(400, levels=(10.0, 60.0))
    u_eff = remove_dead_zone(u, 20.0)
    expected = signal.lfilter([0.0, *PAPER_B], PAPER_A, u_eff)  # z^-1 (b1 + b2 z^-1) / A(z^-1)
    np.testing.assert_allclose(PAPER.simulate(u), expected, rtol=0, atol=1e-10)


def test_simulate_from_measured_initial_conditions() -> None:
    u = _duty(300)
    y = PAPER.simulate(u)
    np.testing.assert_allclose(
        PAPER.simulate(u[150:], y_init=y[150:152]), y[150:], rtol=0, atol=1e-12
    )
    wrong = PAPER.simulate(u[150:])  # from rest it differs at first, then forgets
    assert abs(wrong[2] - y[152]) > 1.0 and abs(wrong[-1] - y[-1]) < 1e-6


def test_model_refuses_inconsistent_coefficients() -> None:
    with pytest.raises(ValueError):
        ArxModel(a=(1.0, 0.5), b=(1.0,), nk=1, na=2, nb=1, Ts_s=0.1)
    with pytest.raises(ValueError):
        ArxModel(a=(2.0, 0.5), b=(1.0,), nk=1, na=1, nb=1, Ts_s=0.1)
    with pytest.raises(ValueError):
        ArxModel.from_polynomials([1.0, 0.5], [1.0, 2.0, 3.0], Ts_s=0.1)


# -- validation -------------------------------------------------------------------------------


def test_fit_percent_is_100_on_noise_free_held_out_data() -> None:
    u = _duty(3000)
    (ue, ye), (uv, yv) = split(u, PAPER.simulate(u), holdout=0.3)
    m = fit_arx(ue, ye, dead_zone=20.0)
    assert fit_percent(m, uv, yv) == pytest.approx(100.0, abs=1e-6)


def test_fit_percent_matches_the_nrmse_definition() -> None:
    u = _duty(2000)
    y = PAPER.simulate(u)
    off = ArxModel.from_polynomials([1.0, -0.7, 0.03], [0.05, 0.35], 0.1, 20.0)
    y_hat = off.simulate(u, y_init=y[:2])
    expected = 100 * (1 - np.linalg.norm(y[2:] - y_hat[2:]) / np.linalg.norm(y[2:] - y[2:].mean()))
    assert fit_percent(off, u, y) == pytest.approx(expected)
    assert 50.0 < fit_percent(off, u, y) < 99.0
    with pytest.raises(ValueError, match="constant"):
        fit_percent(PAPER, np.zeros(50), np.zeros(50))


def test_split_keeps_order_and_proportion() -> None:
    u, y = np.arange(100.0), -np.arange(100.0)
    (ue, ye), (uv, yv) = split(u, y, holdout=0.25)
    assert len(ue) == 75 and len(uv) == 25
    np.testing.assert_array_equal(np.concatenate([ue, uv]), u)
    np.testing.assert_array_equal(np.concatenate([ye, yv]), y)
    with pytest.raises(ValueError):
        split(u, y, holdout=1.0)
