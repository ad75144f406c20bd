"""The paper's bending formula, the circle through three points, and per-finger marker choice."""

from __future__ import annotations

import math
from itertools import permutations

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2", reason="marker tracking needs OpenCV (the [lab] extra)")

from softgrip_lab.vision.bending import bending_deg, circle_through, measure_finger
from softgrip_lab.vision.config import FingerMarkers
from softgrip_lab.vision.markers import Blob, ColorBlobs, Rejected


def independent_y_deg(p: np.ndarray) -> float:
    """y from chord lengths only: R by the law of sines (abc / 4 area), central angle 2 asin."""
    a, b, c = (float(np.linalg.norm(p[i] - p[j])) for i, j in ((1, 2), (0, 2), (0, 1)))
    s = (a + b + c) / 2.0
    area = math.sqrt(max(s * (s - a) * (s - b) * (s - c), 0.0))  # Heron
    radius = a * b * c / (4.0 * area)
    # the pair subtending the largest minor arc is the longest chord (inscribed-angle theorem)
    return math.degrees(2.0 * math.asin(min(1.0, max(a, b, c) / (2.0 * radius))))


def points_on_circle(
    center: tuple[float, float], radius: float, angles_deg: list[float]
) -> np.ndarray:
    """Points at the given polar angles on a circle."""
    t = np.radians(angles_deg)
    return np.stack([center[0] + radius * np.cos(t), center[1] + radius * np.sin(t)], axis=-1)


def test_circle_through_recovers_centre_and_radius() -> None:
    p = points_on_circle((320.5, 241.25), 87.0, [10.0, 47.0, 133.0])
    (u0, v0), r = circle_through(*p)
    assert (u0, v0, r) == pytest.approx((320.5, 241.25, 87.0), abs=1e-9)


@pytest.mark.parametrize(
    "p",
    [
        [(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)],
        [(100.0, 300.0), (100.0, 200.0), (100.0, 100.0)],
        [(5.0, 5.0), (5.0, 5.0), (9.0, 1.0)],  # coincident points: no circle either
        [(3.0, 4.0), (3.0, 4.0), (3.0, 4.0)],
    ],
)
def test_collinear_points_have_no_circle_and_zero_bending(p: list[tuple[float, float]]) -> None:
    assert circle_through(*p) is None
    assert bending_deg(p) == 0.0


def test_formula_matches_the_chord_computation_on_random_triples() -> None:
    rng = np.random.default_rng(7)
    for _ in range(500):
        center = tuple(rng.uniform(-500.0, 1000.0, 2))
        radius = float(rng.uniform(20.0, 5000.0))
        start = float(rng.uniform(0.0, 360.0))
        gaps = rng.uniform(0.5, 80.0, 2)  # consecutive marker gaps (deg): total span < 160
        p = points_on_circle(center, radius, [start, start + gaps[0], start + gaps.sum()])
        want = independent_y_deg(p)
        assert bending_deg(p) == pytest.approx(want, abs=1e-6)
        assert want == pytest.approx(float(gaps.sum()), abs=1e-6)


def test_bending_is_the_same_for_every_marker_order() -> None:
    p = points_on_circle((10.0, 20.0), 50.0, [90.0, 120.0, 150.0])
    values = {round(bending_deg([p[i] for i in order]), 9) for order in permutations(range(3))}
    assert values == {60.0}


def test_nearly_straight_finger_gives_a_small_angle_not_noise() -> None:
    p = points_on_circle((0.0, 1e6), 1e6, [-90.0 - 0.002, -90.0, -90.0 + 0.002])
    assert bending_deg(p) == pytest.approx(0.004, rel=1e-4)


def test_bending_needs_three_points() -> None:
    with pytest.raises(ValueError, match="exactly 3"):
        bending_deg([(0.0, 0.0), (1.0, 0.0)])


def blob(u: float, v: float) -> Blob:
    """A plausible marker blob at (u, v)."""
    return Blob(u, v, 400.0, 0.9)


F1 = FingerMarkers(colors=("red", "yellow", "red"))


def test_measure_finger_uses_two_outer_and_one_middle_marker() -> None:
    p = points_on_circle((300.0, 300.0), 100.0, [60.0, 90.0, 120.0])
    seen = {"red": ColorBlobs((blob(*p[2]), blob(*p[0]))), "yellow": ColorBlobs((blob(*p[1]),))}
    m = measure_finger(seen, F1, "F1")
    assert m.reason is None and m.y_deg == pytest.approx(60.0)
    assert m.center_px == pytest.approx((300.0, 300.0)) and m.radius_px == pytest.approx(100.0)
    assert len(m.points_px) == 3


def test_measure_finger_on_collinear_markers_is_zero_without_a_circle() -> None:
    seen = {"red": ColorBlobs((blob(10, 10), blob(10, 90))), "yellow": ColorBlobs((blob(10, 50),))}
    m = measure_finger(seen, F1, "F1")
    assert m.y_deg == 0.0 and m.center_px is None and m.radius_px is None


@pytest.mark.parametrize(
    ("reds", "yellows", "expect"),
    [
        (1, 1, "F1: 1 marker(s) of 'red' found, expected 2"),
        (3, 1, "F1: 3 marker(s) of 'red' found, expected 2"),
        (2, 0, "F1: 0 marker(s) of 'yellow' found, expected 1"),
        (2, 2, "F1: 2 marker(s) of 'yellow' found, expected 1"),
    ],
)
def test_wrong_marker_counts_give_no_value_and_a_reason(
    reds: int, yellows: int, expect: str
) -> None:
    seen = {
        "red": ColorBlobs(tuple(blob(10 * i, 0) for i in range(reds))),
        "yellow": ColorBlobs(tuple(blob(10 * i, 50) for i in range(yellows))),
    }
    m = measure_finger(seen, F1, "F1")
    assert m.y_deg is None and m.reason == expect


def test_reason_names_the_rejected_blobs() -> None:
    merged = Rejected(Blob(100, 120, 900.0, 0.45), "circularity 0.45 < min_circularity 0.7")
    seen = {"red": ColorBlobs((blob(10, 10),), (merged,)), "yellow": ColorBlobs((blob(10, 50),))}
    m = measure_finger(seen, F1, "F1")
    assert m.y_deg is None
    assert m.reason == (
        "F1: 1 marker(s) of 'red' found, expected 2; rejected: blob at (100, 120) "
        "circularity 0.45 < min_circularity 0.7"
    )


def test_a_color_nobody_detected_counts_as_none_found() -> None:
    m = measure_finger({}, F1, "F1")
    assert m.reason == (
        "F1: 0 marker(s) of 'red' found, expected 2; F1: 0 marker(s) of 'yellow' found, expected 1"
    )


def test_roi_keeps_only_the_fingers_own_markers() -> None:
    p = points_on_circle((300.0, 300.0), 100.0, [60.0, 90.0, 120.0])
    other = [blob(600.0, 50.0), blob(620.0, 60.0)]  # the other finger's markers, same colors
    seen = {
        "red": ColorBlobs((blob(*p[0]), blob(*p[2]), *other)),
        "yellow": ColorBlobs((blob(*p[1]), blob(610.0, 55.0))),
    }
    cfg = FingerMarkers(colors=("red", "yellow", "red"), roi_px=(0, 0, 500, 480))
    assert measure_finger(seen, cfg, "F1").y_deg == pytest.approx(60.0)


def test_a_middle_marker_outside_the_outer_pair_is_a_stray_not_a_bending() -> None:
    p = points_on_circle((300.0, 300.0), 100.0, [60.0, 90.0, 120.0])
    seen = {"red": ColorBlobs((blob(*p[0]), blob(*p[1]))), "yellow": ColorBlobs((blob(*p[2]),))}
    m = measure_finger(seen, F1, "F1")
    assert m.y_deg is None
    assert m.reason == (
        "F1: the 'yellow' marker is not between the 'red' and 'red' ones (a stray blob?)"
    )
