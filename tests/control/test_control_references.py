"""Reference signals: value, rising, finished."""

from __future__ import annotations

import math

import pytest

from softgrip_lab.control import Hold, Ramp, Reference, Triangle


def test_hold() -> None:
    h = Hold(12.5)
    assert isinstance(h, Reference)
    assert [h.value(t) for t in (0.0, 3.0)] == [12.5, 12.5]
    assert not h.rising(1.0)
    assert h.finished(0.0)


def test_ramp_unbounded() -> None:
    r = Ramp(start_deg=5.0, slope_deg_s=2.0, t0_s=1.0)
    assert r.value(0.0) == 5.0  # holds its start before t0
    assert not r.rising(0.5)
    assert r.value(3.5) == pytest.approx(10.0)
    assert r.rising(3.5)
    assert not r.finished(1e6)


def test_ramp_saturates_and_finishes() -> None:
    r = Ramp(start_deg=0.0, slope_deg_s=10.0, t0_s=0.0, to_deg=30.0)
    assert r.value(2.9) == pytest.approx(29.0)
    assert r.rising(2.9) and not r.finished(2.9)
    assert r.value(3.0) == 30.0 and r.value(10.0) == 30.0
    assert r.finished(3.0) and not r.rising(3.0)


def test_negative_ramp_saturates_at_lower_bound() -> None:
    r = Ramp(start_deg=40.0, slope_deg_s=-5.0, t0_s=2.0, to_deg=10.0)
    assert r.value(4.0) == pytest.approx(30.0)
    assert not r.rising(4.0)
    assert not r.finished(4.0)
    assert r.value(100.0) == 10.0 and r.finished(100.0)


@pytest.mark.parametrize(
    ("start", "slope", "to"), [(10.0, 1.0, 5.0), (10.0, -1.0, 20.0), (10.0, 0.0, 11.0)]
)
def test_ramp_that_never_reaches_its_end_is_refused(start: float, slope: float, to: float) -> None:
    with pytest.raises(ValueError, match="never reaches"):
        Ramp(start_deg=start, slope_deg_s=slope, to_deg=to)


@pytest.mark.parametrize(
    ("start", "to", "slope"),
    [(40.0, 20.0, -8.0), (20.0, 40.0, 8.0), (20.0, None, 8.0), (30.0, 30.0, 8.0)],
)
def test_a_ramp_toward_its_target_takes_the_slope_sign_from_it(start, to, slope) -> None:
    r = Ramp.toward(start, 8.0, 1.0, to)
    assert r.slope_deg_s == slope
    if to is not None:
        assert r.value(1.0 + abs(to - start) / 8.0) == pytest.approx(to) and r.finished(100.0)


def test_ramp_refuses_non_finite() -> None:
    with pytest.raises(ValueError, match="slope_deg_s"):
        Ramp(start_deg=0.0, slope_deg_s=math.inf)


def test_triangle_shape() -> None:
    tri = Triangle(base_deg=10.0, amplitude_deg=20.0, period_s=4.0, cycles=2, t0_s=1.0)
    expected = {0.0: 10.0, 1.0: 10.0, 2.0: 20.0, 3.0: 30.0, 4.0: 20.0, 5.0: 10.0, 7.0: 30.0}
    for t, v in expected.items():
        assert tri.value(t) == pytest.approx(v), t
    assert tri.rising(2.0) and tri.rising(6.5)
    assert not tri.rising(4.0) and not tri.rising(0.5)
    assert not tri.finished(8.9)
    assert tri.finished(9.0) and tri.value(9.0) == 10.0 and tri.value(50.0) == 10.0
    assert not tri.rising(9.5)


def test_triangle_negative_amplitude_rises_on_second_half() -> None:
    tri = Triangle(base_deg=30.0, amplitude_deg=-10.0, period_s=2.0, cycles=1)
    assert tri.value(1.0) == pytest.approx(20.0)
    assert not tri.rising(0.5) and tri.rising(1.5)


@pytest.mark.parametrize(("period", "cycles"), [(0.0, 1), (-1.0, 1), (1.0, -1), (1.0, 1.5)])
def test_triangle_validation(period: float, cycles: int) -> None:
    with pytest.raises(ValueError):
        Triangle(base_deg=0.0, amplitude_deg=1.0, period_s=period, cycles=cycles)


def test_references_are_frozen() -> None:
    with pytest.raises(AttributeError):
        Hold(1.0).value_deg = 2.0  # type: ignore[misc]
