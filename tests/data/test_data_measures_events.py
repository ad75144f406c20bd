"""Windows from any event (kind, finger, to, nth) and the reduces of issue 15 in
evaluate_measures, on hand-made samples and events checked against numpy."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from softgrip_lab.data.measures import (
    at_peak_of,
    bound_time,
    evaluate_measures,
    missed_bounds,
    reduce,
)
from softgrip_lab.protocol.models import Measure, WindowBound, uses_forces

STEPS = [SimpleNamespace(kind="ramp", id=None), SimpleNamespace(kind="wait", id="hold")]
EVENTS = [
    {"event": "trial_start", "t_s": 0.0},
    {"event": "step_start", "t_s": 0.0, "index": 0},
    {"event": "mode", "t_s": 0.1, "finger": "F1", "from": "idle", "to": "tracking"},
    {"event": "contact", "t_s": 0.3, "finger": "F2"},
    {"event": "contact", "t_s": 0.4, "finger": "F1"},
    {"event": "mode", "t_s": 0.4, "finger": "F1", "from": "tracking", "to": "force"},
    {"event": "mu_set", "t_s": 0.5, "finger": "F1", "mu": 4.0},
    {"event": "prbs", "t_s": 0.5, "fingers": ["F2"]},
    {"event": "contact", "t_s": 0.6, "finger": "F1"},
    {"event": "mode", "t_s": 0.8, "finger": "F1", "from": "force", "to": "idle"},
    {"event": "mode", "t_s": 0.8, "finger": "F2", "from": "force", "to": "idle"},
    {"event": "trial_end", "t_s": 0.9, "status": "completed"},
]
T = np.round(np.arange(10) * 0.1, 9)
Y = np.array([0.0, 1, 3, 6, 9, 10.5, 10, 9.8, 10, 10])
SAMPLES = pd.DataFrame({"t_s": T, "F1_y_deg": Y, "Fy_N": [0, 1, -4, 2, 3, np.nan, 5, -6, 7, 8.0]})


def bound(**kw) -> WindowBound:
    return WindowBound.model_validate(kw)


@pytest.mark.parametrize(
    ("kw", "expected"),
    [
        ({"event": "contact", "finger": "F1"}, 0.4),
        ({"event": "contact", "finger": "F1", "nth": 2}, 0.6),
        ({"event": "contact", "finger": "F1", "nth": 3}, math.nan),
        ({"event": "mu_set"}, 0.5),
        ({"event": "mode", "finger": "F1", "to": "force"}, 0.4),
        ({"event": "mode", "finger": "F2", "to": "force"}, math.nan),  # F2 never switched
        ({"event": "mode", "nth": 2}, 0.4),
        ({"event": "release"}, 0.8),
        ({"event": "release", "finger": "F2"}, 0.8),
        ({"event": "release", "nth": 3}, math.nan),  # two fingers go idle, once each
        ({"event": "prbs", "finger": "F2"}, 0.5),  # a prbs event lists its fingers
        ({"event": "prbs", "finger": "F1"}, math.nan),
        ({"event": "trial_end", "offset_s": -0.2}, 0.7),
        ({"event": "step_start"}, 0.0),
        ({"event": "prompt"}, math.nan),
    ],
)
def test_an_event_bound_is_the_nth_matching_event(kw: dict, expected: float) -> None:
    got = bound_time(bound(**kw), -1.0, EVENTS, STEPS)
    assert got == pytest.approx(expected, nan_ok=True)


def m(**kw) -> Measure:
    return Measure.model_validate({"signal": "F1_y_deg", **kw})


def _eval(measure: Measure, forces: pd.DataFrame | None = None) -> float:
    return evaluate_measures({"x": measure}, SAMPLES, EVENTS, STEPS, forces=forces)["x"]


def _step_z(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    return (y - y[0]) / (y[-1] - y[0])


def test_the_new_reduces_over_an_event_window_against_numpy() -> None:
    window = {
        "from": {"event": "mode", "finger": "F1", "to": "tracking"},
        "to": {"event": "release"},
    }
    t, y = T[1:9], Y[1:9]  # 0.1 .. 0.8 s
    z = _step_z(t, y)
    assert _eval(m(reduce="argmax_t", **window)) == pytest.approx(t[np.argmax(y)])
    assert _eval(m(reduce="argmin_t", **window)) == pytest.approx(t[np.argmin(y)])
    integral = float(np.sum((y[1:] + y[:-1]) / 2 * np.diff(t)))
    assert _eval(m(reduce="integral", **window)) == pytest.approx(integral)
    assert _eval(m(reduce="overshoot_pct", **window)) == pytest.approx(100 * (z.max() - 1))
    t10, t90 = np.interp(0.1, z[:5], t[:5]), np.interp(0.9, z[:5], t[:5])  # rising part
    assert _eval(m(reduce="rise_time", **window)) == pytest.approx(t90 - t10)
    assert _eval(m(reduce="crossing_t", level=5, **window)) == pytest.approx(0.3 - 1 / 30)
    side = np.sign(y - 10)
    side = side[side != 0]  # 10.5 above, 9.8 below; samples on the level are skipped
    crossings = np.count_nonzero(side[1:] != side[:-1])
    assert _eval(m(reduce="count_crossings", level=10, **window)) == crossings == 2
    # |z - 1| < 10 % from 0.5 s on: the exit from the band between 0.4 s (z = 8/9) and 0.5 s
    exit_t = np.interp(0.9, z[3:5], t[3:5])
    assert _eval(m(reduce="settling_time", band_pct=10, **window)) == pytest.approx(exit_t - 0.1)


def test_abs_applies_to_the_signal_of_a_new_reduce() -> None:
    fy = {"signal": "Fy_N", "reduce": "argmin_t"}
    assert _eval(Measure.model_validate(fy)) == pytest.approx(0.7)  # -6 N
    assert _eval(Measure.model_validate({**fy, "abs": True})) == pytest.approx(0.0)  # |0| N


def test_at_max_of_on_one_time_base_takes_the_peaks_sample() -> None:
    assert _eval(m(at_max_of="Fy_N")) == Y[9]  # Fy peaks (8 N) at 0.9 s
    to = {"event": "contact", "finger": "F1", "nth": 2}
    assert _eval(m(reduce="at_max_of", at_max_of="Fy_N", to=to)) == Y[6]  # 5 N at 0.6 s


def test_at_max_of_across_time_bases_interpolates_at_the_peaks_time() -> None:
    # forces.csv at 1 kHz peaks at 0.234 s: F1's bending is interpolated between 0.2 and 0.3 s
    tf = np.round(np.arange(900) * 0.001, 9)
    forces = pd.DataFrame({"t_s": tf, "Fy_N": -((tf - 0.234) ** 2)})
    assert _eval(m(at_max_of="Fy_N"), forces) == pytest.approx(np.interp(0.234, T, Y))
    # and the other way: a force at the peak of a tick column (F1_y_deg peaks at 0.5 s)
    fy = Measure.model_validate({"signal": "Fy_N", "at_max_of": "F1_y_deg"})
    assert _eval(fy, forces) == pytest.approx(-((0.5 - 0.234) ** 2))


@pytest.mark.parametrize(
    ("y", "other", "expected"),
    [
        ((np.array([0.0, 1.0]), np.array([1.0, 3.0])), (np.array([0.5]), np.array([1.0])), 2.0),
        ((np.array([0.0, 1.0]), np.array([1.0, 3.0])), (np.array([1.0]), np.array([1.0])), 3.0),
        (
            (np.array([0.0, 1.0]), np.array([1.0, 3.0])),
            (np.array([1.5]), np.array([1.0])),
            math.nan,
        ),
        (
            (np.array([0.0, 1.0]), np.array([1.0, np.nan])),
            (np.array([0.5]), np.array([1.0])),
            math.nan,
        ),
        ((np.array([0.0, 1.0]), np.array([1.0, 3.0])), (np.empty(0), np.empty(0)), math.nan),
    ],
)
def test_at_peak_of_across_bases(y, other, expected) -> None:
    assert at_peak_of(y, other, same_base=False) == pytest.approx(expected, nan_ok=True)


def test_a_timed_reduce_needs_the_windows_times() -> None:
    with pytest.raises(ValueError, match="needs the window's times"):
        reduce(Y, m(reduce="integral"))


def test_forces_are_kept_for_a_force_signal_or_an_at_max_of_on_one() -> None:
    assert uses_forces({"a": m(at_max_of="F_N")})
    assert uses_forces({"a": Measure.model_validate({"signal": "Fx_N", "reduce": "max"})})
    assert not uses_forces({"a": m(reduce="max"), "b": m(at_max_of="F2_y_deg")})


def test_the_summarys_reason_names_each_window_that_never_happened() -> None:
    measures = {
        "ok": m(reduce="max", start={"event": "mu_set"}),
        "late": m(reduce="max", start={"event": "contact", "finger": "F1", "nth": 3}),
        "none": m(reduce="max", end={"event": "mode", "finger": "F2", "to": "force"}),
    }
    assert missed_bounds(measures, EVENTS, STEPS) == (
        "measure late: the window bound 'F1 contact #3' never happened in this trial; the value "
        "is empty; measure none: the window bound 'F2 mode to force' never happened in this "
        "trial; the value is empty"
    )
    assert missed_bounds({"ok": measures["ok"]}, EVENTS, STEPS) is None
