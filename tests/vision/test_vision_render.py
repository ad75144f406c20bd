"""The renderer follows the twin's finger geometry, and the tracker recovers y from its frames."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2", reason="marker tracking needs OpenCV (the [lab] extra)")

from softgrip_lab.sim.params import SimParams
from softgrip_lab.sim.render import (
    RenderScene,
    marker_pixels,
    render_frame,
    scene_from_params,
)
from softgrip_lab.vision.bending import measure_frame
from softgrip_lab.vision.config import VisionSettings
from softgrip_lab.vision.overlay import draw_overlay

SCENE = RenderScene()
SETTINGS = VisionSettings()
SWEEP = [float(y) for y in np.arange(0.0, 90.01, 5.0)]


def closed_form_markers(name: str, y_deg: float, params: SimParams) -> np.ndarray:
    """Marker centres (mm): a circle of radius L / theta beside the base, theta = y L / 54.6."""
    p = params.fingers[name]
    inward = -1 if name == "F1" else 1
    s = np.array([p.marker_s0_mm + k * p.marker_spacing_mm for k in range(3)])
    theta = math.radians(y_deg) * p.length_mm / (2 * p.marker_spacing_mm)
    if theta == 0:
        return np.stack([np.full(3, p.base_x_mm), p.base_y_mm + s], axis=-1)
    radius = p.length_mm / theta
    phi = s / radius
    return np.stack(
        [p.base_x_mm + inward * radius * (1 - np.cos(phi)), p.base_y_mm + radius * np.sin(phi)],
        axis=-1,
    )


@pytest.mark.parametrize("y", [0.0, 12.5, 45.0, 90.0])
@pytest.mark.parametrize("name", ["F1", "F2"])
def test_marker_pixels_follow_the_finger_arc(name: str, y: float) -> None:
    params = SimParams()
    cam = SCENE.camera
    mm = closed_form_markers(name, y, params)
    want = np.stack(
        [
            (cam.width - 1) / 2 + cam.px_per_mm * (mm[:, 0] - cam.center_mm[0]),
            (cam.height - 1) / 2 - cam.px_per_mm * (mm[:, 1] - cam.center_mm[1]),
        ],
        -1,
    )
    assert marker_pixels({name: y}, SCENE)[name] == pytest.approx(want, abs=1e-6)


def test_other_sticker_positions_move_the_markers_but_keep_their_angle() -> None:
    params = {"fingers": {"F1": {"marker_s0_mm": 30.0, "marker_spacing_mm": 24.0}}}
    scene = scene_from_params(SimParams.model_validate(params))
    y = {"F1": 40.0, "F2": 20.0}
    moved = marker_pixels(y, scene)["F1"] - marker_pixels(y, SCENE)["F1"]
    assert np.abs(moved).max() > 5.0  # geometry, not the number, places the markers
    m = measure_frame(render_frame(y, scene, np.random.default_rng(0)), SETTINGS)
    assert m.fingers["F1"].y_deg == pytest.approx(40.0, abs=0.5)


def sweep_errors(scene: RenderScene, seed: int) -> dict[str, np.ndarray]:
    """Measured minus true y over 0..90 deg: F1 sweeps up while F2 sweeps down."""
    rng = np.random.default_rng(seed)
    errors: dict[str, list[float]] = {"F1": [], "F2": []}
    for y in SWEEP:
        truth = {"F1": y, "F2": 90.0 - y}  # both at 70 would cross their tips: not a real pose
        m = measure_frame(render_frame(truth, scene, rng), SETTINGS)
        assert m.reasons() == {}, (truth, m.reasons())
        for name, want in truth.items():
            errors[name].append(m.fingers[name].y_deg - want)
    return {k: np.array(v) for k, v in errors.items()}


@pytest.mark.parametrize(("noise", "blur"), [(3.0, 1.0), (6.0, 1.5)])
def test_bending_is_recovered_within_half_a_degree_rms(noise: float, blur: float) -> None:
    scene = replace(SCENE, noise_sigma=noise, blur_sigma_px=blur)
    for name, e in sweep_errors(scene, seed=11).items():
        rms = float(np.sqrt(np.mean(e**2)))
        assert rms <= 0.5, f"{name}: RMS {rms:.3f} deg over 0..90 deg"
        assert np.abs(e).max() < 1.5, name


def test_straight_fingers_measure_close_to_zero() -> None:
    m = measure_frame(
        render_frame({"F1": 0.0, "F2": 0.0}, SCENE, np.random.default_rng(2)), SETTINGS
    )
    for f in m.fingers.values():
        assert 0.0 <= f.y_deg < 0.5


def test_rendering_is_deterministic_for_a_seed() -> None:
    y = {"F1": 30.0, "F2": 60.0}
    a = render_frame(y, SCENE, np.random.default_rng(5))
    b = render_frame(y, SCENE, np.random.default_rng(5))
    c = render_frame(y, SCENE, np.random.default_rng(6))
    assert a.shape == (480, 640, 3) and a.dtype == np.uint8
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_light_is_uneven_and_the_cylinder_is_drawn() -> None:
    scene = replace(SCENE, cylinder_mm=(0.0, 150.0, 20.0), noise_sigma=0.0)
    img = render_frame({"F1": 0.0, "F2": 0.0}, scene, np.random.default_rng(0))
    assert img[5, 5].mean() < 0.8 * img[474, 634].mean()  # background: dark corner vs bright
    u, v = scene.camera.to_px(np.array([0.0, 150.0])).round().astype(int)
    assert abs(int(img[v, u, 0]) - int(img[v, 5, 0])) > 40  # the cylinder top, not background


def test_a_finger_left_out_is_not_drawn() -> None:
    img = render_frame({"F1": 20.0}, SCENE, np.random.default_rng(0))
    m = measure_frame(img, SETTINGS)
    assert m.fingers["F1"].y_deg == pytest.approx(20.0, abs=0.5)
    assert m.fingers["F2"].y_deg is None


def test_overlay_draws_on_a_copy() -> None:
    img = render_frame({"F1": 20.0}, SCENE, np.random.default_rng(0))
    before = img.copy()
    out = draw_overlay(img, measure_frame(img, SETTINGS))
    assert np.array_equal(img, before)
    assert out.shape == img.shape and np.count_nonzero(np.any(out != img, axis=2)) > 500
