"""The arm: exact moves, the object it carries, the stub arm, and the pull-out contact."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softgrip_lab.core.clock import SimClock
from softgrip_lab.core.errors import ConfigError
from softgrip_lab.core.interfaces import Arm, BendingSensor, LoadCell, Valves
from softgrip_lab.sim.contact import StickSlip
from softgrip_lab.sim.drivers import SimArm, SimBending, SimLoadCell, SimValves, StubArm
from softgrip_lab.sim.geometry import FingerGeometry, touch
from softgrip_lab.sim.params import SimParams
from softgrip_lab.sim.world import Scene, build_sim_world

TS = 0.1
QUIET = SimParams.model_validate(
    {
        "fingers": {"F1": {"bending_noise_deg": 0.0}, "F2": {"bending_noise_deg": 0.0}},
        "force_noise_N": 0.0,
        "stiffness_jitter_sigma": 0.0,
    }
)


def tick_until_stopped(arm: Arm, clock: SimClock, limit: int = 10_000) -> int:
    """Advance one sample at a time until the move ends; returns the ticks taken."""
    for k in range(limit):
        if not arm.is_moving():
            return k
        clock.sleep_until(round(clock.now() / TS + 1) * TS)
    raise AssertionError("the arm never stopped")


def test_sim_arm_moves_exactly_the_distance_at_the_speed() -> None:
    clock = SimClock()
    world = build_sim_world(QUIET, Scene(present=False), TS, 0, clock)
    arm = SimArm(world)
    arm.start_move("-Y", 50.0, 62.0)
    clock.sleep_until(1.0)
    assert arm.position_mm() == pytest.approx((0.0, -50.0, 0.0))
    assert arm.is_moving()
    ticks = tick_until_stopped(arm, clock)
    assert arm.position_mm() == (0.0, -62.0, 0.0)  # exactly, no overshoot
    assert ticks == 3  # 62 mm at 5 mm per sample: 13 samples in all
    arm.start_move("+X", 10.0, 3.0)
    tick_until_stopped(arm, clock)
    assert arm.position_mm() == (3.0, -62.0, 0.0)


def test_stop_holds_the_position() -> None:
    clock = SimClock()
    world = build_sim_world(QUIET, Scene(present=False), TS, 0, clock)
    arm = SimArm(world)
    arm.start_move("+Z", 20.0, 100.0)
    clock.sleep_until(0.5)
    arm.stop()
    clock.sleep_until(2.0)
    assert not arm.is_moving()
    assert arm.position_mm() == pytest.approx((0.0, 0.0, 10.0))


@pytest.mark.parametrize(
    "axis, speed, distance",
    [("Y", 1.0, 1.0), ("-Y", 0.0, 1.0), ("-Y", -5.0, 1.0), ("+X", 1.0, -1.0)],
)
def test_bad_moves_are_config_errors(axis: str, speed: float, distance: float) -> None:
    world = build_sim_world(QUIET, Scene(present=False), TS, 0, SimClock())
    with pytest.raises(ConfigError):
        SimArm(world).start_move(axis, speed, distance)


def test_object_on_the_arm_follows_it_turned_into_the_rig_frame() -> None:
    clock = SimClock()
    world = build_sim_world(QUIET, Scene(x_mm=0.0, y_mm=62.5, mount="arm"), TS, 0, clock)
    arm = SimArm(world)
    arm.start_move("-Y", 50.0, 30.0)
    tick_until_stopped(arm, clock)
    # sensor_yaw_deg = 180: the arm's frame is the rig's turned about Z, its -Y is the rig's +Y
    # (out of the grasp past the fingertips)
    assert world.object_position() == (0.0, 92.5)
    arm.start_move("+X", 50.0, 10.0)
    tick_until_stopped(arm, clock)
    assert world.object_position() == (-10.0, 92.5)


def test_yaw_zero_keeps_the_arm_axes() -> None:
    clock = SimClock()
    p = QUIET.model_copy(update={"sensor_yaw_deg": 0.0})
    world = build_sim_world(p, Scene(x_mm=0.0, y_mm=62.5, mount="arm"), TS, 0, clock)
    arm = SimArm(world)
    arm.start_move("-Y", 50.0, 20.0)
    tick_until_stopped(arm, clock)
    assert world.object_position() == (0.0, 42.5)


def test_objects_not_on_the_arm_stay_put() -> None:
    clock = SimClock()
    world = build_sim_world(QUIET, Scene(x_mm=0.0, y_mm=150.0, mount="loadcell"), TS, 0, clock)
    arm = SimArm(world)
    arm.start_move("-Y", 50.0, 30.0)
    tick_until_stopped(arm, clock)
    assert world.object_position() == (0.0, 150.0)


def pull_power_grasp(duty: float, distance: float = 120.0) -> tuple[list[float], list, object]:
    """Hold a power grasp at ``duty`` on both fingers, then pull 50 mm/s along the arm's -Y.

    Returns the load cell's Y reading per sample of the pull, the truths, and the world.
    """
    clock = SimClock()
    world = build_sim_world(QUIET, Scene(x_mm=0.0, y_mm=62.5, mount="arm"), TS, 0, clock)
    valves, arm, cell = SimValves(world), SimArm(world), SimLoadCell(world)
    valves.set_duty({"F1": duty, "F2": duty})
    clock.sleep_until(5.0)
    pulls, truths = [cell.read_wrench().fy], [world.truth()]
    arm.start_move("-Y", 50.0, distance)
    while arm.is_moving():
        clock.sleep_until(round(clock.now() / TS + 1) * TS)
        pulls.append(cell.read_wrench().fy)
        truths.append(world.truth())
    return pulls, truths, world


def test_pulling_a_power_grasp_peaks_then_lets_go() -> None:
    pulls, truths, world = pull_power_grasp(80.0)  # ~98 deg free: past the touch at ~72 deg
    held = pulls[0]
    # the fingertips push the object toward the bases (rig -Y): the load cell reads +Y
    assert held > 0.0 and all(f.in_contact for f in truths[0].fingers.values())
    peak = int(np.argmax(pulls))
    assert pulls[peak] > 1.5 * held  # the hooked tips and the wrap friction resist the pull
    assert 0 < peak < len(pulls) - 1  # a real peak, not the end of the travel
    assert pulls[-1] == 0.0  # the object has left the fingers
    assert not any(f.in_contact for f in world.truth().fingers.values())
    # and the 120 mm travel carries it out of the fingers' reach: nothing is left "released"
    assert world.object_position() == (0.0, 182.5)
    assert not any(f.released for f in world.truth().fingers.values())
    assert all(f.y_touch_deg == math.inf for f in world.truth().fingers.values())


def test_fingertips_let_go_once_the_centre_passes_their_contact_point() -> None:
    _, truths, _ = pull_power_grasp(80.0)
    touch0 = touch(FingerGeometry.from_params("F1", QUIET.fingers["F1"]), 0.0, 62.5, 20.0)
    release = touch0.point_mm[1] - 62.5  # r cos(alpha): ~19.9 mm
    assert 19.0 < release < 20.0
    for t in truths[1:]:
        travel = t.object_mm[1] - 62.5
        held = all(f.in_contact for f in t.fingers.values())
        assert held == (travel < release), travel
    # a short pull stops with the object out of the wrap but between the fingers: released
    _, truths, world = pull_power_grasp(80.0, distance=40.0)
    assert all(f.released and not f.in_contact for f in world.truth().fingers.values())


def test_pull_out_force_grows_with_the_grip() -> None:
    gentle, _, _ = pull_power_grasp(75.0)
    firm, _, _ = pull_power_grasp(90.0)
    assert max(firm) > 1.5 * max(gentle)
    assert max(firm) - firm[0] > max(gentle) - gentle[0]  # more friction on a firmer grip


def test_pulling_an_arm_object_toward_the_bases_does_not_hook() -> None:
    clock = SimClock()
    world = build_sim_world(QUIET, Scene(x_mm=0.0, y_mm=150.0, mount="arm"), TS, 0, clock)
    valves, arm = SimValves(world), SimArm(world)
    valves.set_duty({"F1": 60.0, "F2": 60.0})
    clock.sleep_until(5.0)
    arm.start_move("+Y", 10.0, 2.0)  # rig -Y: the pinch contact points lie behind the centre
    tick_until_stopped(arm, clock)
    assert all(f.in_contact and not f.released for f in world.truth().fingers.values())


def test_stick_slip_friction() -> None:
    f = StickSlip(k_t=0.1, mu_s=0.6, mu_k=0.4)
    assert f.update(1.0, normal_N=1.0) == pytest.approx(-0.1)  # sticking: the spring
    assert f.update(4.0, normal_N=1.0) == pytest.approx(-0.5)
    assert f.slid_mm == 0.0
    assert f.update(2.0, normal_N=1.0) == pytest.approx(-0.4)  # past mu_s N: kinetic
    assert f.slipping and f.slid_mm == pytest.approx(3.0)  # 7 mm moved, 4 mm of it stretch
    assert f.update(2.0, normal_N=1.0) == pytest.approx(-0.4)
    assert f.update(-1.0, normal_N=1.0) == pytest.approx(-0.3)  # reversal: sticks again
    assert f.update(1.0, normal_N=0.0) == 0.0  # contact lost
    assert f.slid_mm == 0.0


def test_wrap_multiplies_the_friction_capacity() -> None:
    f = StickSlip(k_t=0.1, mu_s=0.3, mu_k=0.2)
    assert f.capacity(1.0) == pytest.approx(0.3)
    assert f.capacity(1.0, wrap_rad=2.0) == pytest.approx(0.3 * math.exp(0.6))  # capstan
    assert f.capacity(1.0, wrap_rad=2.0, kinetic=True) == pytest.approx(0.2 * math.exp(0.4))
    assert f.update(20.0, normal_N=1.0, wrap_rad=2.0) == pytest.approx(-0.2 * math.exp(0.4))


def test_stub_arm_integrates_against_the_clock() -> None:
    clock = SimClock()
    arm = StubArm(clock)
    arm.start_move("-Y", 50.0, 60.0)
    clock.sleep_until(0.5)
    assert arm.position_mm() == pytest.approx((0.0, -25.0, 0.0))
    assert arm.is_moving()
    clock.sleep_until(3.0)
    assert not arm.is_moving()
    assert arm.position_mm() == (0.0, -60.0, 0.0)


def test_views_implement_the_device_interfaces() -> None:
    clock = SimClock()
    world = build_sim_world(QUIET, Scene(present=False), TS, 0, clock)
    assert isinstance(SimBending(world), BendingSensor)
    assert isinstance(SimValves(world), Valves)
    assert isinstance(SimLoadCell(world), LoadCell)
    assert isinstance(SimArm(world), Arm)
    assert isinstance(StubArm(clock), Arm)
    assert math.isfinite(SimLoadCell(world).read_wrench().t_s)
