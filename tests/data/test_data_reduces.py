"""The new reduces against independent computations: python-control's step_info on step
responses of real transfer functions, numpy/scipy, a plain-Python crossing counter, and hand
cases for every edge (empty, one sample, NaN, flat)."""

from __future__ import annotations

import inspect
import math

import control as ct
import numpy as np
import pytest
from scipy.integrate import trapezoid

from softgrip_lab.data import reduces as r
from softgrip_lab.data.reduces import REDUCES, apply_reduce

ZETAS = (0.3, 0.7, 1.2)  # under-damped, near-optimal, over-damped
WN = 2.0  # rad/s: rise times 0.66 to 2.2 s, settled well within 20 s
FINE = 0.001  # s, the fine grid the comparisons with step_info use
EPS = 1e-9  # s, float slack on time stamps built by np.arange


def step(zeta: float, dt: float, t_end: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    """The unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), sampled every ``dt``."""
    sys = ct.tf([WN**2], [1.0, 2 * zeta * WN, WN**2])
    t = np.arange(0.0, t_end + dt / 2, dt)
    res = ct.step_response(sys, t)
    return t, np.asarray(res.outputs, dtype=float).ravel()


def info(t: np.ndarray, y: np.ndarray, band_pct: float = 2.0) -> dict[str, float]:
    """step_info on response data (its final value: the last sample)."""
    return ct.step_info(y, T=t, SettlingTimeThreshold=band_pct / 100)


# --- step reduces against step_info ---------------------------------------------------------


@pytest.mark.parametrize("zeta", ZETAS)
def test_rise_time_matches_step_info_within_one_sample(zeta: float) -> None:
    # step_info takes the first sample at or past 10 % and 90 %; rise_time interpolates inside
    # the same two sample intervals, so each end differs by less than one period: |diff| < dt
    t, y = step(zeta, FINE)
    assert y[0] == 0.0  # a strictly proper system: the step starts at 0, as step_info assumes
    assert r.rise_time(t, y) == pytest.approx(info(t, y)["RiseTime"], abs=FINE + EPS)


@pytest.mark.parametrize("zeta", ZETAS)
@pytest.mark.parametrize("band_pct", [2.0, 5.0])
def test_settling_time_matches_step_info_within_one_sample(zeta: float, band_pct: float) -> None:
    # both find the same last sample outside the band; step_info answers the next sample's time,
    # settling_time the interpolated exit between them: 0 <= step_info - ours <= dt
    t, y = step(zeta, FINE)
    ours = r.settling_time(t, y, band_pct)
    theirs = info(t, y, band_pct)["SettlingTime"]
    assert 0.0 <= theirs - ours <= FINE + EPS


@pytest.mark.parametrize("zeta", ZETAS)
def test_overshoot_is_step_info_overshoot(zeta: float) -> None:
    # the same sampled peak and the same final value: equal up to float rounding
    t, y = step(zeta, FINE)
    assert r.overshoot_pct(t, y) == pytest.approx(info(t, y)["Overshoot"], rel=1e-9, abs=1e-12)


def test_overshoot_of_the_under_damped_step_is_the_textbook_value() -> None:
    # 100 exp(-pi zeta / sqrt(1 - zeta^2)) = 37.23 % at zeta 0.3; the 1 ms grid samples the
    # peak within (dt * wn)^2 / 2 of its value, far below 0.01 %
    t, y = step(0.3, FINE)
    assert r.overshoot_pct(t, y) == pytest.approx(
        100 * math.exp(-math.pi * 0.3 / math.sqrt(0.91)), abs=0.01
    )


@pytest.mark.parametrize("zeta", ZETAS)
def test_interpolation_at_the_tick_is_close_to_the_fine_grid_truth(zeta: float) -> None:
    # at the controller's tick (0.1 s) the interpolated times stay within a tenth of a period of
    # step_info on a 0.1 ms grid (measured worst: 4.3 ms, the rise time at zeta 0.3), where
    # step_info's own answers on the coarse grid move in steps of the period
    t_true, y_true = step(zeta, 1e-4)
    truth = info(t_true, y_true)
    t, y = step(zeta, 0.1)
    assert r.rise_time(t, y) == pytest.approx(truth["RiseTime"], abs=0.01)
    assert r.settling_time(t, y, 2.0) == pytest.approx(truth["SettlingTime"], abs=0.01)


@pytest.mark.parametrize("zeta", ZETAS)
def test_a_negative_step_matches_step_info(zeta: float) -> None:
    t, y = step(zeta, FINE)
    si = info(t, -y)
    assert r.rise_time(t, -y) == pytest.approx(si["RiseTime"], abs=FINE + EPS)
    assert 0.0 <= si["SettlingTime"] - r.settling_time(t, -y, 2.0) <= FINE + EPS
    assert r.overshoot_pct(t, -y) == pytest.approx(si["Overshoot"], rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("zeta", ZETAS)
def test_step_reduces_are_relative_to_the_window_start_and_initial_value(zeta: float) -> None:
    # a window opened at t = 7 s on a bending stepping from 20 to 50 deg: the step is y0 -> yf,
    # the settling time counts from the window's first sample, like step_info's from T[0] = 0
    t, y = step(zeta, FINE)
    moved_t, moved_y = t + 7.0, 20.0 + 30.0 * y
    assert r.rise_time(moved_t, moved_y) == pytest.approx(r.rise_time(t, y), abs=1e-6)
    assert r.settling_time(moved_t, moved_y, 2.0) == pytest.approx(
        r.settling_time(t, y, 2.0), abs=1e-6
    )
    assert r.overshoot_pct(moved_t, moved_y) == pytest.approx(r.overshoot_pct(t, y), rel=1e-9)


def test_settling_of_an_error_decaying_to_zero() -> None:
    # 1 - y decays from 1 to ~0: the band is a fraction of the step, so it settles when y does
    # (step_info's band of |yfinal| ~ 0 would never hold)
    t, y = step(0.7, FINE)
    assert r.settling_time(t, 1.0 - y, 2.0) == pytest.approx(r.settling_time(t, y, 2.0), abs=1e-6)


def test_step_reduces_on_hand_built_signals() -> None:
    t = np.arange(11.0)
    assert r.rise_time(t, t) == pytest.approx(8.0)  # a ramp 0 -> 10: 1 to 9 at 1 /s
    assert r.overshoot_pct([0, 1, 2], [0.0, 2.0, 1.0]) == pytest.approx(100.0)
    assert r.overshoot_pct([0, 1, 2], [1.0, 0.0, 0.5]) == pytest.approx(100.0)  # a step down
    assert r.overshoot_pct(t, t) == 0.0
    # 0 -> 1 by t = 1, out to 1.5 at t = 2, back at 1 from t = 3: 5 % band exit at 2.9 s
    assert r.settling_time([0, 1, 2, 3, 4], [0, 1, 1.5, 1, 1], 5.0) == pytest.approx(2.9)
    # the exit from below: 0.9 at t = 2, 1 at t = 3 -> the 5 % edge 0.95 at 2.5 s
    assert r.settling_time([0, 1, 2, 3, 4], [0, 1.2, 0.9, 1, 1], 5.0) == pytest.approx(2.5)
    # a sample on the band's edge (1.5 at 50 %) is outside: the exit is right after it, where
    # step_info answers the next sample
    on_edge = [0.0, 1.0, 1.5, 1.0, 1.0]
    assert r.settling_time([0, 1, 2, 3, 4], on_edge, 50.0) == 2.0
    assert info(np.arange(5.0), np.array(on_edge), 50.0)["SettlingTime"] == 3.0
    assert r.settling_time(t, t, 150.0) == 0.0  # a band wider than the step holds everything


def test_nan_samples_are_dropped_before_a_step_reduce() -> None:
    t, y = step(0.3, 0.01)
    rng = np.random.default_rng(15)
    holes = rng.choice(np.arange(1, t.size - 1), size=200, replace=False)
    y_holes = y.copy()
    y_holes[holes] = np.nan
    keep = np.setdiff1d(np.arange(t.size), holes)
    for reduce_ in (r.rise_time, r.overshoot_pct):
        assert reduce_(t, y_holes) == reduce_(t[keep], y[keep])
    assert r.settling_time(t, y_holes, 2.0) == r.settling_time(t[keep], y[keep], 2.0)


@pytest.mark.parametrize("reduce_", [r.rise_time, r.overshoot_pct])
@pytest.mark.parametrize(
    "y", [[], [1.0], [2.0, 2.0, 2.0], [0.0, 1.0, 0.0], [np.nan, np.nan], [np.nan, 3.0, np.nan]]
)
def test_step_reduces_without_a_step_are_nan(reduce_, y: list[float]) -> None:
    # empty, one sample, flat, back where it began, all NaN, one finite sample: no step
    assert math.isnan(reduce_(np.arange(len(y), dtype=float), y))
    assert math.isnan(r.settling_time(np.arange(len(y), dtype=float), y, 2.0))


@pytest.mark.parametrize("band_pct", [0.0, -2.0, math.nan])
def test_settling_time_without_a_band_is_nan(band_pct: float) -> None:
    t, y = step(0.7, 0.1)
    assert math.isnan(r.settling_time(t, y, band_pct))


# --- time of the extreme, value at another signal's peak ----------------------------------


def noisy(seed: int, n: int = 300) -> tuple[np.ndarray, np.ndarray]:
    """Irregular increasing times and small-integer values (ties on purpose) with NaN holes."""
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.01, 0.2, n)) + 3.0
    y = rng.integers(-5, 6, n).astype(float)
    y[rng.random(n) < 0.1] = np.nan
    return t, y


@pytest.mark.parametrize("seed", range(20))
def test_argmax_and_argmin_are_numpys_first_extreme(seed: int) -> None:
    t, y = noisy(seed)
    assert r.argmax_t(t, y) == t[np.nanargmax(y)]
    assert r.argmin_t(t, y) == t[np.nanargmin(y)]
    first_max = min(tk for tk, yk in zip(t, y) if yk == np.nanmax(y))  # ties: the first one
    assert r.argmax_t(t, y) == first_max


@pytest.mark.parametrize("y", [[], [np.nan], [np.nan, np.nan, np.nan]])
def test_argmax_and_argmin_of_an_empty_window_are_nan(y: list[float]) -> None:
    t = np.arange(len(y), dtype=float)
    assert math.isnan(r.argmax_t(t, y))
    assert math.isnan(r.argmin_t(t, y))


def test_argmax_of_one_sample_is_its_time() -> None:
    assert r.argmax_t([4.2], [1.0]) == 4.2
    assert r.argmin_t([4.2, 4.3], [np.nan, 1.0]) == 4.3


@pytest.mark.parametrize("seed", range(20))
def test_at_max_of_is_the_value_at_the_other_peak(seed: int) -> None:
    _, other = noisy(seed)
    y = np.random.default_rng(seed + 100).normal(size=other.size)
    assert r.at_max_of(y, other) == y[np.nanargmax(other)]


def test_at_max_of_edge_cases() -> None:
    assert r.at_max_of([1.0, 2.0, 3.0], [0.0, 5.0, 5.0]) == 2.0  # the first peak
    assert math.isnan(r.at_max_of([1.0, np.nan, 3.0], [0.0, 5.0, 4.0]))  # y unknown there
    assert r.at_max_of([1.0, 7.0, 3.0], [np.nan, 5.0, 4.0]) == 7.0  # NaN in other skipped
    assert math.isnan(r.at_max_of([1.0, 2.0], [np.nan, np.nan]))
    assert math.isnan(r.at_max_of([], []))
    with pytest.raises(ValueError, match="y has 2 samples and other 3"):
        r.at_max_of([1.0, 2.0], [1.0, 2.0, 3.0])


# --- integral --------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(20))
def test_integral_is_scipys_trapezoid_over_the_finite_samples(seed: int) -> None:
    t, y = noisy(seed)
    keep = ~np.isnan(y)
    assert r.integral(t, y) == pytest.approx(trapezoid(y[keep], t[keep]), rel=1e-12, abs=1e-12)


def test_integral_of_known_functions() -> None:
    t = np.linspace(0.0, math.pi, 1001)
    # the trapezoid's error on sin over [0, pi]: pi h^2 / 12 ~ 8e-6
    assert r.integral(t, np.sin(t)) == pytest.approx(2.0, abs=1e-5)
    assert r.integral([1.0, 1.5, 4.0], [3.0, 3.0, 3.0]) == pytest.approx(9.0)  # 3 N over 3 s
    assert r.integral([0.0, 1.0, 2.0], [0.0, np.nan, 2.0]) == pytest.approx(2.0)  # bridged


@pytest.mark.parametrize("y", [[], [5.0], [np.nan, 5.0]])
def test_integral_under_two_samples_is_nan(y: list[float]) -> None:
    assert math.isnan(r.integral(np.arange(len(y), dtype=float), y))


# --- crossings -------------------------------------------------------------------------------


def crossings_by_hand(t: np.ndarray, y: np.ndarray, level: float) -> tuple[int, float]:
    """A plain loop: walk the samples, remember the last side off the level and where the
    signal first touched the level since then; a change of side is a crossing."""
    count, first = 0, math.nan
    last_side, last_t, last_y, touched = 0, math.nan, math.nan, math.nan
    for tk, yk in zip(t, y):
        if math.isnan(yk):
            continue
        if yk == level:
            touched = tk if math.isnan(touched) else touched
            continue
        side = 1 if yk > level else -1
        if last_side and side != last_side:
            count += 1
            if math.isnan(first):
                if not math.isnan(touched):
                    first = touched
                else:
                    first = last_t + (tk - last_t) * (level - last_y) / (yk - last_y)
        last_side, last_t, last_y, touched = side, tk, yk, math.nan
    return count, first


@pytest.mark.parametrize("seed", range(30))
@pytest.mark.parametrize("level", [0.0, 1.5])
def test_crossings_match_a_plain_loop(seed: int, level: float) -> None:
    # integer values: samples exactly on level 0 are common, and never on 1.5
    t, y = noisy(seed, n=60)
    count, first = crossings_by_hand(t, y, level)
    assert r.count_crossings(t, y, level) == count
    if math.isnan(first):
        assert math.isnan(r.crossing_t(t, y, level))
    else:
        assert r.crossing_t(t, y, level) == pytest.approx(first, rel=1e-12)


@pytest.mark.parametrize(
    ("y", "crossing", "count"),
    [
        ([-1.0, 1.0], 0.5, 1),  # interpolated halfway
        ([1.0, -3.0], 0.25, 1),  # downward counts too
        ([-1.0, 0.0, 1.0], 1.0, 1),  # through a sample on the level
        ([-1.0, 0.0, 0.0, 1.0], 1.0, 1),  # a run on the level: its first sample
        ([-1.0, 0.0, -1.0], math.nan, 0),  # touching and turning back
        ([0.0, 1.0, 2.0], math.nan, 0),  # starting on the level and leaving it
        ([-1.0, 1.0, -1.0, 1.0], 0.5, 3),
        ([-1.0, np.nan, 1.0], 1.0, 1),  # across a NaN hole: interpolated from 0 to 2
        ([2.0, 3.0], math.nan, 0),
        ([1.0], math.nan, 0),  # one sample cannot cross
    ],
)
def test_crossings_by_hand(y: list[float], crossing: float, count: int) -> None:
    t = np.arange(len(y), dtype=float)
    assert r.crossing_t(t, y, 0.0) == pytest.approx(crossing, nan_ok=True)
    assert r.count_crossings(t, y, 0.0) == count


def test_crossings_of_a_sine() -> None:
    # 5 periods of sin(2 pi t) on a grid that never lands on 0.5: 10 crossings, the first at
    # asin(0.5) / (2 pi) = 1/12 s; chord interpolation over 1 ms errs by < 1 us here
    t = np.arange(0.0, 5.0, 0.001) + 0.0003
    y = np.sin(2 * np.pi * t)
    assert r.count_crossings(t, y, 0.5) == 10
    assert r.crossing_t(t, y, 0.5) == pytest.approx(1 / 12, abs=1e-6)


def test_crossings_of_an_empty_window_or_a_nan_level() -> None:
    assert math.isnan(r.count_crossings([], [], 0.0))
    assert math.isnan(r.count_crossings([0.0, 1.0], [np.nan, np.nan], 0.0))
    assert math.isnan(r.crossing_t([], [], 0.0))
    assert math.isnan(r.count_crossings([0.0, 1.0], [-1.0, 1.0], math.nan))
    assert math.isnan(r.crossing_t([0.0, 1.0], [-1.0, 1.0], math.nan))


# --- the table -------------------------------------------------------------------------------


def test_the_table_holds_the_contract_names_with_the_functions_own_parameters() -> None:
    assert set(REDUCES) == {
        "argmax_t",
        "argmin_t",
        "at_max_of",
        "integral",
        "rise_time",
        "settling_time",
        "overshoot_pct",
        "crossing_t",
        "count_crossings",
    }
    for name, spec in REDUCES.items():
        assert spec.fn.__name__ == name
        assert tuple(inspect.signature(spec.fn).parameters) == spec.args
    assert REDUCES["settling_time"].options == ("band_pct",)
    assert REDUCES["at_max_of"].options == ("other",)


def test_apply_reduce_passes_the_options() -> None:
    t = np.arange(4.0)
    assert apply_reduce("crossing_t", t, [0.0, 2.0, 4.0, 6.0], level=3.0) == 1.5
    assert apply_reduce("at_max_of", t, [1.0, 2.0, 3.0, 4.0], other=[0, 9, 1, 2]) == 2.0
    assert apply_reduce("integral", t, [1.0, 1.0, 1.0, 1.0]) == 3.0
    with pytest.raises(ValueError, match="'settling_time': missing option"):
        apply_reduce("settling_time", t, t)


def test_windows_of_different_lengths_are_refused() -> None:
    with pytest.raises(ValueError, match="t has 3 samples and y 2"):
        r.integral([0.0, 1.0, 2.0], [1.0, 2.0])
