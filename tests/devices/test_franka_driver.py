"""The franky arm driver against the franky stand-in (softgrip_lab.testing.franky_standin).

The stand-in follows franky's documents: a pose motion goes to its target along a time-optimal
profile whose cruise speed is the velocity limit times the dynamics factors (and a velocity
motion holds its twist only for its duration, 1 s by default), asynchronous moves are followed
with join_motion, which re-raises the error a motion ended with, and reactions replace the
motion mid-move. Its time is a virtual clock that
the tests advance, so nothing here depends on how busy the machine is.
"""

from __future__ import annotations

import sys
import threading
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.integrate

from softgrip_lab.core.errors import ConfigError, DeviceError
from softgrip_lab.rig.assembly import SupervisedArm
from softgrip_lab.steps.timing import PullStep
from softgrip_lab.testing.franky_standin import Fault, make_franky

HOST = "172.16.0.2"
REFLEX = (
    'libfranka: Move command aborted: motion aborted by reflex! ["cartesian_reflex"]\n'
    "control_command_success_rate: 0.99 packets lost in a row in the last sample: 0"
)


@pytest.fixture
def franky(monkeypatch):
    fr = make_franky()
    monkeypatch.setitem(sys.modules, "franky", fr)
    return fr


def _arm(**kw):
    from softgrip_lab.devices.franka import FrankyArm

    return FrankyArm(HOST, **kw)


def _run(arm, fr, step_s=0.01, limit_s=10.0):
    """Advance robot time until the driver says the move is over; the (t, pos, moving) trace."""
    clock, trace = fr.standin.clock, []
    while clock.now() < limit_s:
        moving = arm.is_moving()
        trace.append((clock.now(), arm.position_mm(), moving))
        if not moving:
            break
        clock.advance(step_s)
    return trace


def test_a_120_mm_pull_at_50_mm_s_completes_and_ends_only_at_the_end(franky) -> None:
    arm = _arm(dynamics_factor=0.1, stop_force_N=20)
    arm.start_move("-Y", 50.0, 120.0)
    trace = _run(arm, franky)
    t_end, (x, y, z), moving = trace[-1]
    assert not moving and y == pytest.approx(-120.0, abs=1e-9) and x == z == pytest.approx(0.0)
    # Moving on every earlier sample, and still short of the distance until the nominal 2.4 s
    assert all(m for _, _, m in trace[:-1])
    assert all(p[1] > -119.0 for t, p, _ in trace if t < 2.3)
    # Time-optimal at 50 mm/s: 2.4 s plus one ramp (0.05 m/s / (0.1 x 13 m/s^2) = 38 ms) and
    # the 10 ms franky holds the target
    assert t_end == pytest.approx(2.4 + 0.038 + 0.010, abs=0.015)


def test_the_pull_is_an_absolute_base_frame_pose_target_at_the_pull_speed(franky) -> None:
    arm = _arm(dynamics_factor=0.1)
    robot = franky.standin.robots[-1]
    start = robot.current_cartesian_state.pose.end_effector_pose
    arm.start_move("-Y", 50.0, 120.0)
    motion = robot.moves[-1]
    assert type(motion).__name__ == "CartesianMotion"
    assert motion.reference_type is franky.ReferenceType.Absolute
    expected = np.array(start.translation) + [0.0, -0.120, 0.0]
    assert np.array(motion.target.translation) == pytest.approx(expected, abs=1e-12)
    assert motion.target.quaternion == pytest.approx(start.quaternion)
    # franky multiplies the motion's and the robot's factors (FR3: 1.7 m/s)
    factor = motion.relative_dynamics_factor * robot.relative_dynamics_factor
    assert factor.velocity * 1.7 == pytest.approx(0.050)
    assert (factor.acceleration, factor.jerk) == pytest.approx((0.1, 0.1))


def test_the_pull_cruises_at_the_commanded_speed(franky) -> None:
    arm = _arm(dynamics_factor=0.1)
    robot = franky.standin.robots[-1]
    arm.start_move("-Y", 50.0, 120.0)
    rows = []
    while arm.is_moving():  # the arm's own velocity, every control step
        rows.append(
            (
                franky.standin.clock.now(),
                robot.current_cartesian_state.velocity.end_effector_twist.linear[1],
            )
        )
        franky.standin.clock.advance(0.001)
    t, v = np.array(rows).T * [[1.0], [1000.0]]
    assert scipy.integrate.trapezoid(v, t) == pytest.approx(-120.0, rel=1e-3)
    cruising = np.abs(v + 50.0) < 1e-6
    assert cruising.sum() / len(v) > 0.95  # 50 mm/s over all but the ramps
    assert v.min() == pytest.approx(-50.0)  # never faster


def test_a_pull_faster_than_the_arm_may_go_is_refused_before_it_moves(franky) -> None:
    arm = _arm(dynamics_factor=0.1)
    with pytest.raises(
        ConfigError,
        match=r"arm: speed_mm_s = 200 mm/s exceeds the limit of "
        r"170 mm/s \(translation velocity limit 1.7 m/s x "
        r"dynamics_factor 0.1\)",
    ):
        arm.start_move("-Y", 200.0, 10.0)
    assert not franky.standin.robots[-1].moves


@pytest.mark.parametrize(
    "axis, vector",
    [
        ("+X", (1, 0, 0)),
        ("-X", (-1, 0, 0)),
        ("+Y", (0, 1, 0)),
        ("+Z", (0, 0, 1)),
        ("-Z", (0, 0, -1)),
    ],
)
def test_each_axis_moves_in_the_base_frame(franky, axis, vector) -> None:
    arm = _arm()
    arm.start_move(axis, 20.0, 10.0)
    *_, (_, pos, moving) = _run(arm, franky)
    assert not moving and pos == pytest.approx(tuple(10.0 * v for v in vector), abs=1e-6)


def test_a_reflex_mid_move_is_the_arms_message_not_a_timeout(franky) -> None:
    arm = _arm()
    robot = franky.standin.robots[-1]
    robot.faults.append(Fault(1.0, REFLEX))
    arm.start_move("-Y", 50.0, 120.0)
    with pytest.raises(
        DeviceError,
        match=r"franka: the arm aborted the move: libfranka: Move "
        r"command aborted: motion aborted by reflex",
    ) as err:
        _run(arm, franky)
    assert isinstance(err.value.__cause__, franky.ControlException)
    assert franky.standin.clock.now() == pytest.approx(1.0, abs=0.011)  # seen at once
    assert not arm.is_moving()
    # The arm now refuses moves until its errors are recovered
    with pytest.raises(DeviceError, match=r"move refused: .*Reflex"):
        arm.start_move("-Y", 50.0, 10.0)


def _pull(arm, fr, step):
    """Run a pull step through the rig's supervised arm on the stand-in's clock."""
    clock = fr.standin.clock
    ctx = SimpleNamespace(now=0.0, arm=SupervisedArm(arm, clock, "devices.arm (franky)"))
    run = step.run(ctx)
    for _ in range(10_000):
        next(run)
        clock.advance(0.1)
        ctx.now = clock.now()


def test_a_reflex_fails_the_pull_step_with_its_message(franky) -> None:
    arm = _arm()
    franky.standin.robots[-1].faults.append(Fault(1.0, REFLEX))
    step = PullStep(kind="pull", axis="-Y", speed_mm_s=50.0, distance_mm=120.0)
    with pytest.raises(
        DeviceError,
        match=r"devices.arm \(franky\) at t = 1.00 s: franka: the "
        r"arm aborted the move: .*aborted by reflex",
    ):
        _pull(arm, franky, step)


def test_the_pull_step_finishes_on_the_real_duration(franky) -> None:
    step = PullStep(kind="pull", axis="-Y", speed_mm_s=50.0, distance_mm=120.0)
    arm = _arm()
    with pytest.raises(StopIteration):
        _pull(arm, franky, step)
    assert arm.position_mm()[1] == pytest.approx(-120.0, abs=1e-9)
    assert franky.standin.clock.now() == pytest.approx(2.5)  # well within the 5.8 s timeout


def _resisting_after(fr, mm: float, newtons: float):
    """An object that pulls back with ``newtons`` (along Y) once the arm went ``mm`` along -Y."""
    y0 = fr.standin.robots[-1].current_cartesian_state.pose.end_effector_pose.translation[1]
    return lambda p: (0.0, newtons if (y0 - p[1]) * 1000.0 > mm else 0.0, 0.0)


def test_a_force_limit_reaction_mid_move_is_reported(franky) -> None:
    arm = _arm(stop_force_N=20)
    robot = franky.standin.robots[-1]
    robot.external_force = _resisting_after(franky, 40.0, 25.0)
    arm.start_move("-Y", 50.0, 120.0)
    with pytest.raises(
        DeviceError,
        match=r"force-limit reaction: the force on the arm exceeded "
        r"stop_force_N = 20 N; the arm stopped after 4\d\.\d "
        r"of 120 mm",
    ):
        _run(arm, franky)
    assert type(robot.moves[-1]).__name__ == "CartesianStopMotion"  # franky's reaction
    assert franky.standin.clock.now() < 1.0 and not robot.is_in_control
    y = arm.position_mm()[1]
    franky.standin.clock.advance(1.0)
    assert arm.position_mm()[1] == y  # it stays stopped


def test_a_reaction_whose_callback_comes_late_is_still_reported(franky) -> None:
    franky.standin.hold_callbacks = True  # franky runs callbacks on another thread, later
    arm = _arm(stop_force_N=20, reaction_grace_s=60.0)
    franky.standin.robots[-1].external_force = _resisting_after(franky, 40.0, 25.0)
    arm.start_move("-Y", 50.0, 120.0)
    done = threading.Event()

    def executor() -> None:  # like franky's callback thread, at its own pace
        while not done.wait(0.01):
            franky.standin.deliver_callbacks()

    thread = threading.Thread(target=executor)
    thread.start()
    try:
        with pytest.raises(DeviceError, match="force-limit reaction"):
            _run(arm, franky)
    finally:
        done.set()
        thread.join()


def test_a_reaction_whose_callback_never_comes_is_an_unexpected_stop(franky) -> None:
    franky.standin.hold_callbacks = True
    arm = _arm(stop_force_N=20, reaction_grace_s=0.0)
    franky.standin.robots[-1].external_force = _resisting_after(franky, 40.0, 25.0)
    step = PullStep(kind="pull", axis="-Y", speed_mm_s=50.0, distance_mm=120.0)
    with pytest.raises(
        DeviceError,
        match=r"unexpected stop: the move ended after 4\d\.\d of "
        r"120 mm without a stop command",
    ):
        _pull(arm, franky, step)
    assert franky.standin.clock.now() < 1.5  # not the step's timeout


def test_stop_mid_move_stops_and_the_next_move_runs(franky) -> None:
    arm = _arm()
    robot = franky.standin.robots[-1]
    arm.start_move("+X", 50.0, 120.0)
    franky.standin.clock.advance(1.0)
    assert arm.is_moving()
    arm.stop()
    assert not arm.is_moving() and not robot.is_in_control
    x = arm.position_mm()[0]
    # 1 s at 50 mm/s less the start ramp's loss; franky's pose stop returns to where it began
    assert x == pytest.approx(50.0 - 0.5 * 50.0 * 50.0 / 1300.0, abs=1e-6)
    assert type(robot.moves[-1]).__name__ == "CartesianStopMotion"
    franky.standin.clock.advance(1.0)
    assert arm.position_mm()[0] == x
    arm.start_move("-X", 50.0, 10.0)  # no stored error left behind
    *_, (_, pos, moving) = _run(arm, franky)
    assert not moving and pos[0] == pytest.approx(x - 10.0, abs=1e-6)


def test_close_stops_and_releases_the_arm(franky) -> None:
    arm = _arm()
    robot = franky.standin.robots[-1]
    arm.start_move("-Y", 50.0, 120.0)
    franky.standin.clock.advance(0.5)
    arm.close()
    assert not robot.is_in_control
    y = robot.current_cartesian_state.pose.end_effector_pose.translation[1]
    franky.standin.clock.advance(1.0)
    assert robot.current_cartesian_state.pose.end_effector_pose.translation[1] == y
    with pytest.raises(DeviceError, match="the arm was closed"):
        arm.start_move("-Y", 50.0, 10.0)
    arm.close()  # twice is fine


def test_a_move_shorter_than_the_ramp_still_reaches_its_distance(franky) -> None:
    arm = _arm()
    step = PullStep(kind="pull", axis="-Y", speed_mm_s=100.0, distance_mm=1.0)
    # Too short to reach 100 mm/s at 1.3 m/s^2 (a triangle peaking at 36 mm/s), yet complete
    with pytest.raises(StopIteration):
        _pull(arm, franky, step)
    assert arm.position_mm()[1] == pytest.approx(-1.0, abs=1e-9)


def test_bad_axis_and_speed_are_refused(franky) -> None:
    arm = _arm()
    with pytest.raises(ConfigError, match=r"unknown axis 'Y'"):
        arm.start_move("Y", 50.0, 10.0)
    with pytest.raises(ConfigError, match=r"speed_mm_s = 0 mm/s and distance_mm = 10 mm"):
        arm.start_move("-Y", 0.0, 10.0)


def test_a_stuck_stop_is_reported(franky) -> None:
    arm = _arm(stop_timeout_s=0.001)
    arm.start_move("-Y", 50.0, 120.0)
    franky.standin.clock.advance(1.0)
    with pytest.raises(DeviceError, match="did not stop within 0.001 s"):
        arm.stop()


def test_missing_franky_says_how_to_install(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "franky", None)  # import fails as if not installed
    from softgrip_lab.devices.franka import franky_arm

    with pytest.raises(ConfigError, match=r"pip install 'softgrip-lab\[franka\]'"):
        franky_arm({"driver": "franky", "host": HOST}, None)


def test_connection_failure_is_a_device_error(franky) -> None:
    from softgrip_lab.devices.franka import FrankyArm

    franky.standin.connect_error = "libfranka: Connection timeout"
    with pytest.raises(
        DeviceError, match="franka at 10.0.0.9: cannot connect: libfranka: Connection timeout"
    ):
        FrankyArm("10.0.0.9")


def test_rig_entry_without_host_is_refused(franky) -> None:
    from softgrip_lab.devices.franka import franky_arm

    with pytest.raises(ConfigError, match="missing 'host'"):
        franky_arm({"driver": "franky"}, None)


def test_rig_entry_sets_the_dynamics_factor(franky) -> None:
    from softgrip_lab.devices.franka import franky_arm

    franky_arm({"driver": "franky", "host": HOST, "dynamics_factor": 0.05}, None)
    assert franky.standin.robots[-1].relative_dynamics_factor.velocity == 0.05
