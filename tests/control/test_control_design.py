"""Controller design on the paper's plant: loops, poles and gain limits against independent sums."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from scipy import signal

from softgrip_lab.control import PAPER_A, PAPER_B, ControllerGains
from softgrip_lab.control.arx import ArxModel
from softgrip_lab.control.finger import force_controller, tracking_controller
from softgrip_lab.control.gain_design import (
    classify,
    closed_loop_poles,
    design_check,
    ecdf,
    gain_grid,
    loop_transfer_functions,
    max_abs_pole,
    max_abs_poles,
    open_loops,
    ramp_response,
    root_locus_data,
    stable_gain_range,
    step_response,
    tracking_threshold,
)

GAINS = ControllerGains()
TS = 0.1
MODEL = ArxModel.from_polynomials(PAPER_A, PAPER_B, Ts_s=TS, dead_zone_pct=20.0)


def _char_poly(c_num: list[float], c_den: list[float]) -> np.ndarray:
    """Characteristic polynomial c_den A + c_num B of the unity loop C G, by hand."""
    return np.polyadd(np.polymul(c_den, PAPER_A), np.polymul(c_num, PAPER_B))


def _sorted(z: np.ndarray) -> np.ndarray:
    return np.sort_complex(np.round(np.asarray(z, complex), 12))


def _force_char(k: float) -> np.ndarray:
    return _char_poly([k, -k * GAINS.z_f], [1.0, -1.0])


def _tracking_char(k: float) -> np.ndarray:
    return _char_poly([k, -k * GAINS.z_t], [1.0, -2.0, 1.0])


def _first_unstable(char, ks: np.ndarray) -> float:
    """Brute force: the first gain of a grid with a root on or outside the unit circle."""
    radii = np.array([np.max(np.abs(np.roots(char(k)))) for k in ks])
    assert radii.max() >= 1.0
    return float(ks[np.argmax(radii >= 1.0)])


def _brute_limit(char, k_top: float) -> float:
    """The first unstable gain on a 1e-3 grid over (0, k_top], then on a 1e-6 grid below it."""
    coarse = _first_unstable(char, np.arange(1, round(k_top * 1000) + 1) * 1e-3)
    return _first_unstable(char, coarse - 1e-3 + np.arange(1, 1001) * 1e-6)


# -- loops and poles ------------------------------------------------------------------------


def test_loop_transfer_functions_are_the_papers() -> None:
    tfs = loop_transfer_functions(PAPER_A, PAPER_B, GAINS, TS)
    assert set(tfs) == {"G", "D_t", "D_f", "L_t", "L_f", "T_t", "T_f"}
    assert all(tf.dt == TS for tf in tfs.values())
    num, den = ct.tfdata(tfs["D_t"])
    np.testing.assert_allclose(num[0][0], tracking_controller(GAINS).num[1:])  # K_t (z - z_t)
    np.testing.assert_allclose(den[0][0], [1.0, -2.0, 1.0])
    num, den = ct.tfdata(tfs["D_f"])
    np.testing.assert_allclose(num[0][0], force_controller(GAINS).num)
    np.testing.assert_allclose(den[0][0], [1.0, -1.0])
    # Both loops have integrators: unit DC gain from reference to bending.
    assert ct.dcgain(tfs["T_t"]) == pytest.approx(1.0)
    assert ct.dcgain(tfs["T_f"]) == pytest.approx(1.0)


def test_open_loop_plant_numbers() -> None:
    G = loop_transfer_functions(PAPER_A, PAPER_B, GAINS, TS)["G"]
    np.testing.assert_allclose(np.sort(ct.poles(G).real), [0.0507, 0.7148], atol=5e-5)
    np.testing.assert_allclose(ct.zeros(G).real, [-8.839], atol=5e-4)
    assert ct.dcgain(G) == pytest.approx(1.4805, abs=5e-5)


def test_force_loop_poles() -> None:
    poles = closed_loop_poles(PAPER_A, PAPER_B, GAINS)["force"]
    np.testing.assert_allclose(
        _sorted(poles), _sorted(np.roots(_force_char(GAINS.K_f))), atol=1e-10
    )
    paper = [0.0977, 0.8296 - 0.1524j, 0.8296 + 0.1524j]
    np.testing.assert_allclose(_sorted(poles), _sorted(np.array(paper)), atol=5e-5)


def test_tracking_loop_poles() -> None:
    poles = closed_loop_poles(PAPER_A, PAPER_B, GAINS)["tracking"]
    np.testing.assert_allclose(
        _sorted(poles), _sorted(np.roots(_tracking_char(GAINS.K_t))), atol=1e-10
    )
    paper = [0.017, 0.8994 - 0.077j, 0.8994 + 0.077j, 0.9497]
    np.testing.assert_allclose(_sorted(poles), _sorted(np.array(paper)), atol=5e-4)


def test_numpy_closed_loop_poles_are_python_controls_feedback_poles() -> None:
    """The checks find the poles with numpy alone; python-control's feedback loops agree."""
    tfs = loop_transfer_functions(PAPER_A, PAPER_B, GAINS, TS)
    mine = closed_loop_poles(PAPER_A, PAPER_B, GAINS)
    for loop, T in (("tracking", "T_t"), ("force", "T_f")):
        np.testing.assert_allclose(_sorted(mine[loop]), _sorted(ct.poles(tfs[T])), atol=1e-9)


def test_batched_pole_magnitudes_are_the_scalar_ones() -> None:
    num, den = open_loops(PAPER_A, PAPER_B, GAINS)["tracking"]
    ks = np.logspace(-4, 2, 300)
    np.testing.assert_allclose(
        max_abs_poles(num, den, ks), [max_abs_pole(num, den, k) for k in ks], rtol=1e-9
    )
    # where the leading coefficient cancels a pole has gone to infinity, as in max_abs_pole
    assert max_abs_poles([-1.0, 0.0], [1.0, -0.5], np.array([0.5, 1.0]))[1] == math.inf


def test_open_loops_leave_the_gain_out() -> None:
    num, den = open_loops(PAPER_A, PAPER_B, GAINS)["force"]
    np.testing.assert_allclose(np.polyadd(den, GAINS.K_f * num), _force_char(GAINS.K_f))
    num, den = open_loops(PAPER_A, PAPER_B, GAINS)["tracking"]
    np.testing.assert_allclose(np.polyadd(den, GAINS.K_t * num), _tracking_char(GAINS.K_t))


# -- stable gain ranges -----------------------------------------------------------------------


def test_force_gain_limit_against_brute_force() -> None:
    num, den = open_loops(PAPER_A, PAPER_B, GAINS)["force"]
    k_min, k_max = stable_gain_range(num, den)
    brute = _brute_limit(_force_char, 3.0)
    assert k_min == 0.0
    assert brute - 1e-6 <= k_max <= brute + 1e-12
    assert k_max == pytest.approx(1.92, abs=0.005)
    assert max_abs_pole(num, den, k_max) == pytest.approx(1.0, abs=1e-9)


def test_tracking_gain_limit_against_brute_force() -> None:
    num, den = open_loops(PAPER_A, PAPER_B, GAINS)["tracking"]
    k_min, k_max = stable_gain_range(num, den)
    brute = _brute_limit(_tracking_char, 0.6)
    assert k_min == 0.0
    assert brute - 1e-6 <= k_max <= brute + 1e-12
    assert k_max == pytest.approx(0.338, abs=0.001)
    # Small gains really are stable (the double integrator's poles move inwards).
    assert all(max_abs_pole(num, den, k) < 1.0 for k in np.logspace(-6, math.log10(0.33), 50))


def test_stable_range_of_simple_loops() -> None:
    # 1 + K (z - 0.5)/(z - 0.9): the one root stays in (0.5, 0.9) for every K > 0.
    assert stable_gain_range([1.0, -0.5], [1.0, -0.9]) == (0.0, math.inf)
    # 1 + K/(z - 1.5): root 1.5 - K, inside the circle for 0.5 < K < 2.5.
    k_min, k_max = stable_gain_range([1.0], [1.0, -1.5])
    assert k_min == pytest.approx(0.5, rel=1e-9) and k_max == pytest.approx(2.5, rel=1e-9)
    # 1 + K/((z - 3)(z - 0.5)): the roots always sum to 3.5, so one has |z| >= 1.75.
    assert stable_gain_range([1.0], np.poly([3.0, 0.5])) is None


def test_stable_range_picks_the_interval_near_the_gain() -> None:
    # 1 + K (-z)/(z - 0.5): root 0.5/(1 - K) runs out through +inf at K = 1 and comes back from
    # -inf: stable for 0 < K < 0.5 and again for K > 1.5.
    num, den = [-1.0, 0.0], [1.0, -0.5]
    assert stable_gain_range(num, den) == pytest.approx((0.0, 0.5), rel=1e-9)
    assert stable_gain_range(num, den, near=3.0) == pytest.approx((1.5, math.inf), rel=1e-9)
    assert max_abs_pole(num, den, 1.0) == math.inf


# -- design check ---------------------------------------------------------------------------


def test_design_check_with_the_paper_gains() -> None:
    check = design_check(MODEL, GAINS)
    assert check.ok
    assert check.tracking.status == "stable" and check.force.status == "stable"
    assert check.messages == [
        "tracking loop (D_t, K_t = 0.066): stable, largest pole magnitude 0.950",
        "force loop (D_f, K_f = 0.21): stable, largest pole magnitude 0.843",
    ]
    assert check.force.stable_range == pytest.approx((0.0, 1.919), abs=5e-4)
    assert check.tracking.stable_range == pytest.approx((0.0, 0.3382), abs=5e-4)
    assert check.force.max_abs_pole == pytest.approx(abs(0.8296 + 0.1524j), abs=1e-4)


def test_design_check_flags_an_unstable_force_gain() -> None:
    check = design_check(MODEL, GAINS.model_copy(update={"K_f": 2.5}))
    assert not check.ok and check.force.status == "unstable"
    expected = max(abs(np.roots(_force_char(2.5))))
    assert check.force.max_abs_pole == pytest.approx(expected)
    assert check.force.message == (
        f"force loop (D_f, K_f = 2.5): unstable, largest pole magnitude {expected:#.3g}; "
        "stable for 0 < K_f < 1.92"
    )


def test_design_check_flags_a_marginal_tracking_gain() -> None:
    check = design_check(MODEL, GAINS.model_copy(update={"K_t": 0.3}))
    assert check.ok and check.tracking.status == "marginal"
    assert check.tracking.message.startswith("tracking loop (D_t, K_t = 0.3): marginal, largest")
    assert check.tracking.message.endswith("; stable for 0 < K_t < 0.338")


def test_classify_thresholds() -> None:
    assert [classify(m) for m in (0.5, 0.98, 0.981, 0.9999, 1.0, 1.2)] == [
        "stable",
        "stable",
        "marginal",
        "marginal",
        "unstable",
        "unstable",
    ]


def test_design_check_of_an_identified_model_uses_its_polynomials() -> None:
    model = ArxModel.from_polynomials([1.0, -0.8, 0.05], [0.05, 0.3], Ts_s=0.05)
    check = design_check(model, GAINS)
    char = np.polyadd(
        np.polymul([1.0, -1.0], model.den), GAINS.K_f * np.polymul([1.0, -GAINS.z_f], model.num)
    )
    np.testing.assert_allclose(_sorted(check.force.poles), _sorted(np.roots(char)), atol=1e-10)


# -- root locus and responses -----------------------------------------------------------------


def test_root_locus_matches_python_control_and_is_continuous() -> None:
    L0 = ct.tf(*open_loops(PAPER_A, PAPER_B, GAINS)["force"], TS)
    data = root_locus_data(L0)
    ref = ct.root_locus_map(L0, data.gains[::50]).loci
    for mine, theirs in zip(data.branches[::50], ref, strict=True):
        np.testing.assert_allclose(_sorted(mine), _sorted(theirs), atol=1e-8)
    np.testing.assert_allclose(_sorted(data.branches[0]), _sorted(np.roots(data.den)), atol=1e-9)
    steps = np.abs(np.diff(data.branches, axis=0))
    in_view = np.abs(data.branches[1:]) < 25.0  # the refined region: 3 x |zero| = 26.5
    assert steps[in_view].max() < 0.09  # 1 % of |zero|: no jumps across the break-in point
    # One branch ends at z_f = 0.44, one at -8.84, one heads for -infinity.
    end = data.branches[-1]
    assert np.min(np.abs(end - 0.44)) < 1e-3 and np.min(np.abs(end + 8.839)) < 1e-2
    assert np.min(end.real) < -100.0


def test_root_locus_chosen_gain_and_explicit_grid() -> None:
    data = root_locus_data(
        open_loops(PAPER_A, PAPER_B, GAINS)["force"], gain_grid(1e-3, 10.0, 100), refine=False
    )
    assert data.branches.shape == (101, 3)
    np.testing.assert_allclose(
        _sorted(data.poles_at(GAINS.K_f)), _sorted(np.roots(_force_char(GAINS.K_f))), atol=1e-12
    )
    np.testing.assert_allclose(np.sort(data.zeros.real), [-8.839, 0.44], atol=5e-4)


def test_step_and_ramp_responses_against_dlsim() -> None:
    tfs = loop_transfer_functions(PAPER_A, PAPER_B, GAINS, TS)
    step = step_response(tfs["T_f"], n=80, amplitude_deg=2.0)
    num = np.polymul([GAINS.K_f, -GAINS.K_f * GAINS.z_f], PAPER_B)
    expected = signal.dlsim((num, _force_char(GAINS.K_f), TS), step.ref)[1][:, 0]
    np.testing.assert_allclose(step.y, expected, atol=1e-10)
    np.testing.assert_allclose(step.t_s, np.arange(80) * TS)
    assert step.y[-1] == pytest.approx(2.0, abs=1e-3)  # type 1: no steady-state step error
    ramp = ramp_response(tfs["T_t"], n=300, slope_deg_s=5.0)
    assert ramp.ref[-1] == pytest.approx(5.0 * 299 * TS)
    assert abs(ramp.error[-1]) < 1e-4 < ramp.error.max()  # type 2: no steady-state ramp error


def test_tracking_threshold_is_the_80th_percentile_of_the_error_magnitude() -> None:
    errors = np.concatenate([np.linspace(-10, 10, 201), [np.nan]])
    assert tracking_threshold(errors) == pytest.approx(8.0)
    assert tracking_threshold(errors, percentile=50.0) == pytest.approx(5.0)
    values, frac = ecdf(np.abs(errors))
    assert frac[np.searchsorted(values, 8.0, side="right") - 1] == pytest.approx(0.8, abs=0.01)
    with pytest.raises(ValueError):
        tracking_threshold([np.nan])


# -- each finger's own plant: the twin's F2 -------------------------------------------------


def _twin_plant(finger: str) -> tuple[list[float], list[float]]:
    from softgrip_lab.sim.params import default_fingers

    p = default_fingers()[finger]  # type: ignore[index]
    return [1.0, p.a1, p.a2], [p.b1, p.b2]


def _ct_max_abs(
    a: list[float], b: list[float], ctrl_num: list[float], ctrl_den: list[float], k: float
) -> float:
    """Largest pole magnitude of python-control's feedback(K C G, 1): independent of ours."""
    loop = ct.tf([k * c for c in ctrl_num], ctrl_den, TS) * ct.tf(b, a, TS)
    return float(np.max(np.abs(ct.poles(ct.feedback(loop, 1)))))


@pytest.mark.parametrize(
    ("finger", "k_t_max", "k_f_max"), [("F1", 0.338, 1.92), ("F2", 0.290, 2.60)]
)
def test_each_fingers_stable_ranges_against_python_control(
    finger: str, k_t_max: float, k_f_max: float
) -> None:
    """The twin's F2 (slow pole 0.85) goes unstable above K_t ~ 0.29, F1 above 0.338."""
    a, b = _twin_plant(finger)
    model = ArxModel.from_polynomials(a, b, Ts_s=TS, dead_zone_pct=20.0)
    check = design_check(model, GAINS)
    loops = (
        (check.tracking, [1.0, -GAINS.z_t], [1.0, -2.0, 1.0], k_t_max),
        (check.force, [1.0, -GAINS.z_f], [1.0, -1.0], k_f_max),
    )
    for loop, c_num, c_den, expected in loops:
        k_min, k_max = loop.stable_range
        assert k_min == 0.0 and k_max == pytest.approx(expected, abs=0.005)
        assert _ct_max_abs(a, b, c_num, c_den, k_max * (1 - 1e-4)) < 1.0
        assert _ct_max_abs(a, b, c_num, c_den, k_max * (1 + 1e-4)) > 1.0
        # and by brute force on numpy roots of the characteristic polynomial written out here
        ks = np.linspace(k_max * 0.99, k_max * 1.01, 2001)
        radii = [
            np.max(np.abs(np.roots(np.polyadd(np.polymul(c_den, a), k * np.polymul(c_num, b)))))
            for k in ks
        ]
        assert ks[np.argmax(np.array(radii) >= 1.0)] == pytest.approx(k_max, rel=2e-5)


def test_the_twins_f2_at_k_t_031_is_unstable_and_f1_marginal() -> None:
    gains = GAINS.model_copy(update={"K_t": 0.31})
    f1 = design_check(MODEL, gains)
    f2 = design_check(ArxModel.from_polynomials(*_twin_plant("F2"), Ts_s=TS), gains)
    assert f1.tracking.status == "marginal" and f2.tracking.status == "unstable"
    a, b = _twin_plant("F2")
    assert f2.tracking.max_abs_pole == pytest.approx(
        _ct_max_abs(a, b, [1.0, -GAINS.z_t], [1.0, -2.0, 1.0], 0.31), rel=1e-9
    )
    assert f2.tracking.message == (
        f"tracking loop (D_t, K_t = 0.31): unstable, largest pole magnitude "
        f"{f2.tracking.max_abs_pole:#.4g}; stable for 0 < K_t < 0.290"
    )
