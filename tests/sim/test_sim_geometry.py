"""Finger kinematics: arcs, bending at touch for the paper's object positions, contact normals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softgrip_lab.sim.geometry import (
    FingerGeometry,
    arc_points,
    marker_from_theta,
    theta_from_marker,
    touch,
    touch_bending,
)
from softgrip_lab.sim.params import SimParams

P = SimParams()
F1 = FingerGeometry.from_params("F1", P.fingers["F1"])
F2 = FingerGeometry.from_params("F2", P.fingers["F2"])
R = 20.0


def closed_form_arc(
    base: tuple[float, float], inward: int, length: float, theta: float, s: np.ndarray
) -> np.ndarray:
    """Circle of radius L/theta centred beside the base, swept from the base by s/R."""
    radius = length / theta
    cx = base[0] + inward * radius
    phi = s / radius
    return np.stack([cx - inward * radius * np.cos(phi), base[1] + radius * np.sin(phi)], axis=-1)


@pytest.mark.parametrize("theta", [0.3, 1.0, 2.0, 3.5, 5.5])
@pytest.mark.parametrize("finger", [F1, F2])
def test_arc_points_match_the_closed_form(finger: FingerGeometry, theta: float) -> None:
    s = np.linspace(0.0, finger.length_mm, 25)
    got = arc_points(finger, theta, s)
    want = closed_form_arc(
        (finger.base_x_mm, finger.base_y_mm), finger.inward, finger.length_mm, theta, s
    )
    np.testing.assert_allclose(got, want, atol=1e-9)
    # arc length between neighbours equals the chord's arc: every point lies on the circle
    seg = np.hypot(*np.diff(got, axis=0).T)
    chord = 2 * (finger.length_mm / theta) * np.sin(theta * np.diff(s) / finger.length_mm / 2)
    np.testing.assert_allclose(seg, chord, rtol=1e-9)


def test_straight_finger_points_plus_y() -> None:
    pts = arc_points(F1, 0.0, np.array([0.0, 50.0, 107.0]))
    np.testing.assert_allclose(pts, [[75.0, 65.0], [75.0, 115.0], [75.0, 172.0]], atol=1e-12)
    bent = arc_points(F1, 1e-9, np.array([107.0]))
    np.testing.assert_allclose(bent, [[75.0, 172.0]], atol=1e-6)


def test_fingers_bend_toward_the_axis() -> None:
    tip1 = arc_points(F1, 1.0, np.array([107.0]))[0]
    tip2 = arc_points(F2, 1.0, np.array([107.0]))[0]
    assert tip1[0] < 75.0 and tip2[0] > -75.0
    np.testing.assert_allclose(tip1, [-tip2[0], tip2[1]], atol=1e-12)


def test_marker_angle_conversion() -> None:
    assert marker_from_theta(F1, theta_from_marker(F1, 33.0)) == pytest.approx(33.0)
    # three markers 27.3 mm apart on an arc of curvature theta/L subtend theta * 54.6 / L
    assert theta_from_marker(F1, 54.6 / 107.0 * 90.0) == pytest.approx(math.pi / 2)


def test_pinch_position_is_touched_by_both_fingers_at_25_to_45_deg() -> None:
    y1, y2 = touch_bending(F1, 0.0, 150.0, R), touch_bending(F2, 0.0, 150.0, R)
    assert 25.0 <= y1 <= 45.0
    assert y1 == pytest.approx(y2, abs=1e-9)


def test_power_position_is_touched_at_50_to_80_deg() -> None:
    y1, y2 = touch_bending(F1, 0.0, 62.5, R), touch_bending(F2, 0.0, 62.5, R)
    assert 50.0 <= y1 <= 80.0
    assert y1 == pytest.approx(y2, abs=1e-9)
    assert y1 > touch_bending(F1, 0.0, 150.0, R)  # the fingers must curl further to hook it


@pytest.mark.parametrize("x, y", [(5.0, 140.0), (12.5, 150.0), (-8.0, 100.0)])
def test_mirrored_positions_give_mirrored_touch(x: float, y: float) -> None:
    assert touch_bending(F1, x, y, R) == pytest.approx(touch_bending(F2, -x, y, R), abs=1e-9)


def test_object_shifted_toward_f1_is_touched_by_f1_first() -> None:
    y1, y2 = touch_bending(F1, 12.5, 150.0, R), touch_bending(F2, 12.5, 150.0, R)
    assert y1 < y2 < math.inf


def test_touch_is_where_the_arc_first_reaches_r_plus_w() -> None:
    t = touch(F1, 0.0, 150.0, R)
    assert t is not None
    reach = R + F1.half_thickness_mm
    s = np.linspace(0.0, F1.length_mm, 20001)
    at = np.hypot(*(arc_points(F1, t.theta_rad, s) - [0.0, 150.0]).T).min()
    before = np.hypot(*(arc_points(F1, t.theta_rad - 1e-3, s) - [0.0, 150.0]).T).min()
    assert at == pytest.approx(reach, abs=1e-3)
    assert before > reach
    # the normal points from the contact point (on the cylinder surface) to the centre
    assert math.hypot(*t.normal) == pytest.approx(1.0)
    np.testing.assert_allclose(np.add(t.point_mm, np.multiply(R, t.normal)), [0.0, 150.0])
    assert t.normal[0] < -0.9  # F1 squeezes the pinched object toward -X


def test_power_grasp_contact_hooks_over_the_object() -> None:
    t = touch(F1, 0.0, 62.5, R)
    assert t is not None and t.normal[1] < -0.9  # the fingertip presses from the +Y side
    assert t.s_mm == pytest.approx(F1.length_mm)  # with its very tip
    np.testing.assert_allclose(t.tip_mm, arc_points(F1, t.theta_rad, np.array([107.0]))[0])
    assert t.point_mm[1] > 62.5 + 0.99 * R  # on the object's far (+Y) side


def test_pinch_pushes_toward_the_bases() -> None:
    t1, t2 = touch(F1, 0.0, 150.0, R), touch(F2, 0.0, 150.0, R)
    assert t1 is not None and t2 is not None
    assert t1.normal[1] < -0.1 and t2.normal[1] == pytest.approx(t1.normal[1])  # both toward -Y
    assert t1.normal[0] == pytest.approx(-t2.normal[0])


def test_lever_is_the_moment_arm_of_the_push_about_the_base() -> None:
    for x, y in [(0.0, 150.0), (0.0, 62.5), (12.5, 150.0)]:
        t = touch(F1, x, y, R)
        assert t is not None
        rx, ry = t.point_mm[0] - F1.base_x_mm, t.point_mm[1] - F1.base_y_mm
        assert t.lever_mm == pytest.approx(abs(rx * t.normal[1] - ry * t.normal[0]))
    # the curled power grasp pushes nearer the base than the pinch: a shorter lever
    assert touch(F1, 0.0, 62.5, R).lever_mm < touch(F1, 0.0, 150.0, R).lever_mm


def test_wrap_angle_is_the_turning_from_base_to_contact() -> None:
    pinch, power = touch(F1, 0.0, 150.0, R), touch(F1, 0.0, 62.5, R)
    assert pinch is not None and power is not None
    assert power.wrap_rad == pytest.approx(power.theta_rad * power.s_mm / F1.length_mm)
    assert power.wrap_rad > 2.0  # the power grasp wraps the object
    assert pinch.wrap_rad < 1.0


def test_out_of_reach_never_touches() -> None:
    assert touch_bending(F1, 0.0, 260.0, R) == math.inf
    assert touch(F1, 0.0, 260.0, R) is None


def test_overlapping_the_straight_finger_touches_at_zero() -> None:
    assert touch_bending(F1, 75.0 - 25.0, 100.0, R) == 0.0


def test_touch_moves_smoothly_with_the_object() -> None:
    ys = [touch_bending(F1, 0.0, 62.5 + d, R) for d in np.linspace(0.0, 60.0, 61)]
    steps = np.diff(ys)
    assert np.all(steps < 0.0)  # pulling toward the tips opens the fingers
    assert np.max(np.abs(steps)) < 2.0
