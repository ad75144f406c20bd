"""The simulated world: contact forces, object motion, load cell, determinism."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest

from softgrip_lab.core.clock import SimClock
from softgrip_lab.core.errors import ConfigError
from softgrip_lab.sim.contact import STANDARD_GRAVITY, ContactLaw
from softgrip_lab.sim.drivers import SimArm, SimLoadCell, SimValves
from softgrip_lab.sim.geometry import FingerGeometry, touch
from softgrip_lab.sim.params import F2_PLANT, SimParams
from softgrip_lab.sim.world import (
    FORCE_NOISE_TAG,
    OWN_NOISE_BLOCK,
    Scene,
    SimWorld,
    build_sim_world,
)

TS = 0.1
PINCH = Scene(x_mm=0.0, y_mm=150.0, mount="loadcell")
PLATE_FRICTION_N = 0.09 * SimParams().object_mass_kg * STANDARD_GRAVITY
F1_PLANT = {k: getattr(SimParams().fingers["F1"], k) for k in F2_PLANT}


def params(**overrides: Any) -> SimParams:
    """Default twin, noise and jitter off unless overridden."""
    base: dict[str, Any] = {
        "fingers": {"F1": {"bending_noise_deg": 0.0}, "F2": {"bending_noise_deg": 0.0}},
        "force_noise_N": 0.0,
        "stiffness_jitter_sigma": 0.0,
    }
    return SimParams.model_validate(base | overrides)


def hold(world: SimWorld, duty: dict[str, float], seconds: float, clock: SimClock) -> None:
    """Hold duties for a while (the ARX settles in about 2 s)."""
    SimValves(world).set_duty(duty)
    clock.sleep_until(clock.now() + seconds)


def make(scene: Scene, p: SimParams | None = None, seed: int = 0) -> tuple[SimWorld, SimClock]:
    clock = SimClock()
    return build_sim_world(p or params(), scene, TS, seed, clock), clock


def test_no_object_never_any_force() -> None:
    world, clock = make(Scene(present=False), params(force_noise_N=0.0))
    cell = SimLoadCell(world)
    for duty in (30.0, 60.0, 100.0):
        hold(world, {"F1": duty, "F2": duty}, 5.0, clock)
        w = cell.read_wrench()
        assert (w.fx, w.fy, w.fz) == (0.0, 0.0, 0.0)
        assert not any(f.in_contact for f in world.truth().fingers.values())
        assert world.truth().fingers["F1"].y_touch_deg == math.inf


def test_force_grows_with_free_bending_beyond_touch() -> None:
    world, clock = make(PINCH)
    forces, seen, free = [], [], []
    for duty in (30.0, 45.0, 55.0, 70.0, 90.0):
        hold(world, {"F1": duty}, 5.0, clock)
        f1 = world.truth().fingers["F1"]
        forces.append(world.wrench().fx)
        seen.append(f1.y_seen_deg)
        free.append(f1.y_free_deg)
    assert forces[0] == 0.0  # duty 30 % bends ~15 deg: short of the touch at ~27 deg
    # F1 pushes toward rig -X, which the load cell (turned 180 deg) reads as +X
    assert all(0.0 < a < b for a, b in itertools.pairwise(forces[1:]))
    t1 = world.truth().fingers["F1"]
    p = SimParams().fingers["F1"]
    law = ContactLaw(
        p.bending_stiffness_Nmm_per_deg,
        p.onset_gain,
        p.wrap_onset_deg,
        p.wrap_gain,
        p.onset_force_fraction,
    )
    lever = touch(FingerGeometry.from_params("F1", p), 0.0, 150.0, 20.0).lever_mm
    x = t1.y_free_deg - t1.y_touch_deg
    assert x > p.wrap_onset_deg
    assert t1.normal_N == pytest.approx(
        p.bending_stiffness_Nmm_per_deg
        * (p.onset_force_fraction * p.wrap_onset_deg + x - p.wrap_onset_deg)
        / lever
    )
    assert t1.normal_N == pytest.approx(law.normal_force(x, lever))
    assert t1.y_seen_deg == pytest.approx(t1.y_touch_deg + law.seen_rise(x))
    # the camera sees less bending than the free finger would have
    assert all(s < f for s, f in zip(seen[1:], free[1:]))
    assert np.all(np.diff(seen) > 0.0)


def test_conforming_finger_barely_loads_and_barely_shows() -> None:
    law = ContactLaw(0.88, 0.2, 10.0, 0.7, 0.3)
    assert law.normal_force(5.0, 100.0) == pytest.approx(0.88 * 0.3 * 5.0 / 100.0)
    assert law.seen_rise(5.0) == pytest.approx(1.0)
    # past the onset both grow at the full rates
    assert law.normal_force(30.0, 100.0) - law.normal_force(20.0, 100.0) == pytest.approx(0.088)
    assert law.seen_rise(30.0) - law.seen_rise(20.0) == pytest.approx(7.0)


def test_two_fingers_on_the_pinch_cancel_in_x_and_add_in_y() -> None:
    twin = {"bending_noise_deg": 0.0, "bending_stiffness_Nmm_per_deg": 0.88, **F1_PLANT}
    twin["dead_zone_pct"] = SimParams().fingers["F1"].dead_zone_pct  # F1's valve too
    same = params(fingers={"F1": {"bending_noise_deg": 0.0}, "F2": twin})
    world, clock = make(PINCH, same)
    hold(world, {"F1": 60.0, "F2": 60.0}, 5.0, clock)
    t = world.truth()
    f1, f2 = t.fingers["F1"].force_N, t.fingers["F2"].force_N
    w = world.wrench()
    assert f1[0] < -0.1 and f2[0] == pytest.approx(-f1[0], abs=1e-12)
    assert w.fx == pytest.approx(0.0, abs=1e-12)
    # both squeeze the pinched object toward the bases (rig -Y): the load cell reads +Y
    assert f1[1] == pytest.approx(f2[1]) and f1[1] < 0.0
    assert w.fy == pytest.approx(-2 * f1[1])


def test_the_load_cell_sees_the_fingers_difference_in_x() -> None:
    world, clock = make(PINCH)  # F2 is slightly softer by default
    hold(world, {"F1": 60.0, "F2": 60.0}, 5.0, clock)
    t = world.truth()
    f1, f2 = t.fingers["F1"].force_N, t.fingers["F2"].force_N
    w = world.wrench()
    assert w.fx == pytest.approx(-(f1[0] + f2[0])) and w.fx > 0.0  # F1's push, reads +X
    assert w.fy == pytest.approx(-(f1[1] + f2[1])) and w.fy > 0.0


def test_without_the_sensor_yaw_the_load_cell_reads_in_the_rig_frame() -> None:
    world, clock = make(PINCH, params(sensor_yaw_deg=0.0))
    hold(world, {"F1": 60.0}, 5.0, clock)
    f1 = world.truth().fingers["F1"].force_N
    w = world.wrench()
    assert (w.fx, w.fy) == pytest.approx(f1) and w.fx < 0.0


def test_measured_bending_stays_free_until_touch() -> None:
    world, clock = make(PINCH)
    hold(world, {"F1": 30.0}, 5.0, clock)
    f1 = world.truth().fingers["F1"]
    assert world.measured_bending()["F1"] == f1.y_free_deg


@pytest.mark.parametrize("mount, fixed", [("loadcell", False), ("plate", True)])
def test_fixed_objects_never_move(mount: str, fixed: bool) -> None:
    world, clock = make(Scene(x_mm=12.5, y_mm=150.0, mount=mount, fixed=fixed))  # type: ignore[arg-type]
    hold(world, {"F1": 100.0}, 10.0, clock)
    assert world.truth().fingers["F1"].normal_N > 0.2
    assert world.object_position() == (12.5, 150.0)


def test_free_object_stays_under_a_light_touch() -> None:
    world, clock = make(Scene(x_mm=12.5, y_mm=150.0, mount="plate", fixed=False))
    hold(world, {"F1": 35.0}, 10.0, clock)
    f1 = world.truth().fingers["F1"]
    assert 0.0 < f1.normal_N < PLATE_FRICTION_N  # touching, below plate friction
    assert world.object_position() == (12.5, 150.0)


def test_free_object_slides_along_an_imbalanced_push() -> None:
    world, clock = make(Scene(x_mm=12.5, y_mm=150.0, mount="plate", fixed=False))
    hold(world, {"F1": 80.0}, 10.0, clock)
    x, y = world.object_position()
    assert x < 12.5 - 5.0 and y < 150.0  # F1 alone pushes it toward -X and the bases
    # it stops once the finger force has fallen to the plate friction
    before = world.object_position()
    hold(world, {"F1": 80.0}, 5.0, clock)
    assert world.object_position() == pytest.approx(before, abs=1e-6)
    assert math.hypot(*world.truth().net_force_N) <= PLATE_FRICTION_N + 1e-9


def test_plate_object_is_not_on_the_load_cell() -> None:
    world, clock = make(Scene(x_mm=0.0, y_mm=150.0, mount="plate", fixed=True))
    hold(world, {"F1": 70.0}, 5.0, clock)
    assert world.truth().fingers["F1"].normal_N > 0.0
    assert (world.wrench().fx, world.wrench().fy) == (0.0, 0.0)


def record(seed: int, p: SimParams, ticks: int = 80) -> np.ndarray:
    """Bending and wrench as the engine would read them, with a duty ramp, per tick."""
    world, clock = make(PINCH, p, seed)
    valves, rows = SimValves(world), []
    for k in range(ticks):
        y, w = world.measured_bending(), world.wrench()
        rows.append([y["F1"], y["F2"], w.fx, w.fy, w.fz])
        valves.set_duty({"F1": 20.0 + k, "F2": 20.0 + k})
        clock.sleep_until((k + 1) * TS)
    return np.array(rows)


def test_same_seed_same_data_different_seed_different_noise() -> None:
    noisy = SimParams()
    a, b, c = record(3, noisy), record(3, noisy), record(4, noisy)
    np.testing.assert_array_equal(a, b)
    assert np.all(a[:, :2] != c[:, :2])
    assert np.all(a[:, 4] != c[:, 4])


def test_noise_levels_are_per_finger() -> None:
    rows = record(11, SimParams(), ticks=400)
    quiet = record(11, params(), ticks=400)
    resid = rows - quiet
    assert np.std(resid[:, 0]) == pytest.approx(0.4, rel=0.15)
    assert np.std(resid[:, 1]) == pytest.approx(0.5, rel=0.15)
    assert np.std(resid[:, 4]) == pytest.approx(0.002, rel=0.15)


def test_stiffness_jitter_varies_per_trial_and_is_seeded() -> None:
    p = params(stiffness_jitter_sigma=0.08)
    ks = [make(PINCH, p, s)[0].truth().fingers["F1"].stiffness_Nmm_per_deg for s in range(40)]
    assert ks[0] == make(PINCH, p, 0)[0].truth().fingers["F1"].stiffness_Nmm_per_deg
    ratio = np.log(np.array(ks) / 0.88)
    assert 0.04 < np.std(ratio) < 0.13
    still = make(PINCH, params(), 5)[0].truth().fingers["F1"].stiffness_Nmm_per_deg
    assert still == 0.88


def test_bad_settings_are_config_errors() -> None:
    with pytest.raises(ConfigError):
        Scene(radius_mm=0.0)
    with pytest.raises(ConfigError):
        SimWorld(params(), PINCH, 0.0, 0)
    world, _ = make(PINCH)
    with pytest.raises(ConfigError):
        SimValves(world).set_duty({"F3": 10.0})


def test_random_draws_are_a_fixed_sequence_whatever_happens() -> None:
    """The world's generator: 2 stiffness factors at creation, then 5 normals per sample (F1,
    F2, X, Y, Z of the load-cell sample at the control sample); the load cell's: X, Y, Z of the
    99 other load-cell samples of each later sample (rate_hz * Ts = 100), always."""
    p = SimParams()
    for scene in (
        Scene(present=False),
        Scene(x_mm=0.0, y_mm=62.5, mount="arm"),
        Scene(x_mm=12.5, y_mm=150.0, mount="plate", fixed=False),
    ):
        clock = SimClock()
        world = build_sim_world(p, scene, TS, 7, clock)
        SimValves(world).set_duty({"F1": 90.0, "F2": 90.0})
        clock.sleep_until(3.0)
        if scene.mount == "arm":
            SimArm(world).start_move("-Y", 50.0, 120.0)
        clock.sleep_until(6.0)
        ref = np.random.default_rng(7)
        ref.lognormal(0.0, p.stiffness_jitter_sigma, size=2)
        k = world.truth().sample
        for _ in range(k):
            ref.standard_normal(5)
        own = ref.standard_normal(5)  # the last sample's
        assert world._noise == own.tolist()
        # drawn ahead in whole blocks (the same numbers): the generator is where they end
        ref.standard_normal(5 * (-(k + 1) % OWN_NOISE_BLOCK))
        assert world._rng.bit_generator.state == ref.bit_generator.state
        stream = np.random.default_rng(np.random.SeedSequence([7, FORCE_NOISE_TAG]))
        others = stream.standard_normal(3 * 99 * world.truth().sample)[-3 * 99 :]
        last = np.asarray(world.force_samples(world.truth().sample - 1)[0][1])
        # Fz is noise only: the stream's Z numbers, then the world's own at the control sample
        np.testing.assert_array_equal(last[:-1, 3], p.force_noise_N * others[2::3])
        assert last[-1, 3] == SimLoadCell(world).read_wrench().fz == p.force_noise_N * own[4]
