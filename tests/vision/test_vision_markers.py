"""Marker detection on rendered frames: missing, extra and touching markers, red's hue wrap."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from pydantic import ValidationError

cv2 = pytest.importorskip("cv2", reason="marker tracking needs OpenCV (the [lab] extra)")

from softgrip_lab.sim.render import RenderScene, marker_pixels, render_frame
from softgrip_lab.vision.bending import measure_frame
from softgrip_lab.vision.config import FingerMarkers, HsvRange, MarkerColor, VisionSettings
from softgrip_lab.vision.markers import detect_all, detect_all_full, detect_markers

SCENE = RenderScene()
SETTINGS = VisionSettings()
R_PX = SCENE.marker_radius_mm * SCENE.camera.px_per_mm
Y = {"F1": 35.0, "F2": 50.0}
RED_BGR = (40, 40, 210)


def frame(y: dict[str, float] = Y, scene: RenderScene = SCENE, seed: int = 0) -> np.ndarray:
    """A rendered frame with the default noise and blur."""
    return render_frame(y, scene, np.random.default_rng(seed))


def disk(img: np.ndarray, center: np.ndarray, radius: float, bgr: tuple[int, int, int]) -> None:
    """Paint a filled anti-aliased disk (sub-pixel centre)."""
    c = np.round(np.asarray(center) * 16).astype(int)
    cv2.circle(img, (int(c[0]), int(c[1])), round(radius * 16), bgr, -1, cv2.LINE_AA, 4)


def hue_of(bgr: tuple[int, int, int]) -> int:
    """OpenCV's 8-bit hue of one BGR color."""
    return int(cv2.cvtColor(np.array([[bgr]], np.uint8), cv2.COLOR_BGR2HSV)[0, 0, 0])


def test_every_finger_is_measured_on_a_clean_frame() -> None:
    m = measure_frame(frame(), SETTINGS)
    assert m.reasons() == {}
    for name, y in Y.items():
        assert m.fingers[name].y_deg == pytest.approx(y, abs=0.5)


def test_detected_centroids_lie_on_the_true_marker_centres() -> None:
    truth = marker_pixels(Y, SCENE)
    seen = detect_all(frame(), SETTINGS)
    for name, colors in (("F1", ("red", "yellow", "red")), ("F2", ("blue", "green", "blue"))):
        for centre, color in zip(truth[name], colors):
            d = min(np.hypot(b.u - centre[0], b.v - centre[1]) for b in seen[color].blobs)
            assert d < 0.25


@pytest.mark.parametrize("seed", range(8))
def test_windowed_detection_equals_full_frame_detection(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    y = {"F1": float(rng.uniform(0, 90)), "F2": float(rng.uniform(0, 50))}
    scene = replace(SCENE, cylinder_mm=(0.0, 150.0, 20.0), noise_sigma=6.0)
    img = frame(y, scene, seed)
    assert detect_all(img, SETTINGS) == detect_all_full(img, SETTINGS)


def test_detect_markers_finds_one_colors_blobs() -> None:
    blobs = detect_markers(frame(), SETTINGS.colors["red"], SETTINGS)
    assert len(blobs) == 2
    assert all(350 < b.area < 520 and b.circularity > 0.8 for b in blobs)


def test_a_painted_over_marker_leaves_the_finger_without_a_value() -> None:
    img = frame()
    middle = marker_pixels(Y, SCENE)["F1"][1]
    disk(img, middle, R_PX + 3, SCENE.body_bgr)
    m = measure_frame(img, SETTINGS)
    assert m.fingers["F1"].y_deg is None
    assert m.fingers["F1"].reason == "F1: 0 marker(s) of 'yellow' found, expected 1"
    assert m.fingers["F2"].y_deg == pytest.approx(Y["F2"], abs=0.5)


def test_an_extra_marker_leaves_the_finger_without_a_value() -> None:
    img = frame()
    disk(img, np.array([320.0, 440.0]), R_PX, RED_BGR)
    m = measure_frame(img, SETTINGS)
    assert m.fingers["F1"].y_deg is None
    assert m.fingers["F1"].reason == "F1: 3 marker(s) of 'red' found, expected 2"


def test_two_touching_markers_of_one_color_merge_and_are_rejected_not_guessed() -> None:
    img = frame()
    base, middle = marker_pixels(Y, SCENE)["F1"][:2]
    away = (base - middle) / np.linalg.norm(base - middle)
    disk(img, base + away * (2 * R_PX - 1.0), R_PX, RED_BGR)  # a second sticker touching it
    m = measure_frame(img, SETTINGS)
    reason = m.fingers["F1"].reason
    assert m.fingers["F1"].y_deg is None
    assert reason.startswith("F1: 1 marker(s) of 'red' found, expected 2; rejected: blob at")
    assert "< min_circularity 0.7 (touching markers?)" in reason


def tips_touching_y() -> float:
    """The symmetric bending at which F1's and F2's tip markers just touch (bisection)."""
    lo, hi = 40.0, 75.0
    for _ in range(50):
        mid = (lo + hi) / 2
        p = marker_pixels({"F1": mid, "F2": mid}, SCENE)
        gap = np.linalg.norm(p["F1"][2] - p["F2"][2]) - 2 * R_PX
        lo, hi = (mid, hi) if gap > 0 else (lo, mid)
    return lo


def test_touching_markers_of_different_colors_are_both_measured() -> None:
    y = tips_touching_y()
    img = frame({"F1": y, "F2": y})
    assert len(detect_markers(img, SETTINGS.colors["red"], SETTINGS)) == 2
    m = measure_frame(img, SETTINGS)
    for name in ("F1", "F2"):
        assert m.fingers[name].y_deg == pytest.approx(y, abs=0.5)


def test_red_is_detected_on_both_sides_of_the_hue_wrap() -> None:
    magenta_red, orange_red = (75, 40, 210), (40, 58, 210)
    assert hue_of(magenta_red) >= 172 and hue_of(orange_red) <= 4
    scene = SCENE.with_markers("F1", (magenta_red, (30, 200, 230), orange_red))
    img = frame(scene=scene)
    assert len(detect_markers(img, SETTINGS.colors["red"], SETTINGS)) == 2
    assert measure_frame(img, SETTINGS).fingers["F1"].y_deg == pytest.approx(Y["F1"], abs=0.5)
    low_only = MarkerColor(ranges=(SETTINGS.colors["red"].ranges[0],))
    assert len(detect_markers(img, low_only, SETTINGS)) == 1  # the wrap needs its second range


def test_speckle_of_marker_color_is_removed_by_the_opening() -> None:
    img = frame()
    rng = np.random.default_rng(3)
    for u, v in zip(rng.integers(0, 640, 300), rng.integers(0, 480, 300)):
        img[v, u] = RED_BGR
    m = measure_frame(img, SETTINGS)
    assert m.fingers["F1"].y_deg == pytest.approx(Y["F1"], abs=0.5)


def test_shared_colors_need_search_windows() -> None:
    same = {
        "F1": FingerMarkers(colors=("red", "yellow", "red")),
        "F2": FingerMarkers(colors=("red", "yellow", "red")),
    }
    with pytest.raises(ValidationError, match="share color"):
        VisionSettings(fingers=same)
    windows = {
        "F1": FingerMarkers(colors=("red", "yellow", "red"), roi_px=(320, 0, 640, 480)),
        "F2": FingerMarkers(colors=("red", "yellow", "red"), roi_px=(0, 0, 320, 480)),
    }
    settings = VisionSettings(fingers=windows)
    scene = SCENE.with_markers("F2", SCENE.fingers["F1"].marker_bgr)
    m = measure_frame(frame(scene=scene), settings)
    assert m.fingers["F2"].y_deg == pytest.approx(Y["F2"], abs=0.5)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lo": (170, 100, 50), "hi": (5, 255, 255)}, "takes two ranges"),
        ({"lo": (0, 100, 50), "hi": (180, 255, 255)}, "h must lie in 0..179"),
        ({"lo": (0, 100, 50), "hi": (10, 256, 255)}, "s must lie in 0..255"),
    ],
)
def test_hsv_ranges_are_checked(kwargs: dict, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        HsvRange(**kwargs)


def test_unknown_color_and_bad_area_bounds_are_rejected() -> None:
    with pytest.raises(ValidationError, match="unknown color"):
        VisionSettings(fingers={"F1": FingerMarkers(colors=("red", "pink", "red"))})
    with pytest.raises(ValidationError, match="must be < max_area_px"):
        VisionSettings(min_area_px=500, max_area_px=400)


def test_a_frame_that_is_not_bgr_uint8_is_refused() -> None:
    with pytest.raises(ValueError, match="BGR uint8"):
        measure_frame(np.zeros((480, 640), np.uint8), SETTINGS)


def test_a_stray_blob_replacing_a_lost_marker_is_caught_by_the_order_check() -> None:
    img = frame()
    base, middle, tip = marker_pixels(Y, SCENE)["F1"]
    disk(img, tip, R_PX + 3, SCENE.body_bgr)  # the tip sticker is lost...
    disk(img, base + (base - middle), R_PX, RED_BGR)  # ...and a red thing lies beyond the base
    m = measure_frame(img, SETTINGS)
    assert m.fingers["F1"].y_deg is None
    assert "the 'yellow' marker is not between the 'red' and 'red' ones" in m.fingers["F1"].reason
