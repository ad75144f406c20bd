"""The franky stand-in does what franky's documents say (no driver involved)."""

from __future__ import annotations

import numpy as np
import pytest

from softgrip_lab.testing.franky_standin import Fault, make_franky


@pytest.fixture
def fr():
    return make_franky()


def _robot(fr, factor=0.1):
    robot = fr.Robot("172.16.0.2")
    robot.relative_dynamics_factor = factor
    return robot


def _y(robot) -> float:
    return robot.current_cartesian_state.pose.end_effector_pose.translation[1]


def _sampled(robot, fr, motion, step_s=0.001):
    """Start ``motion`` asynchronously and sample (t, y, vy) every ``step_s`` until it ends."""
    robot.move(motion, asynchronous=True)
    rows = []
    while robot.is_in_control:
        state = robot.current_cartesian_state
        rows.append(
            (
                fr.standin.clock.now(),
                state.pose.end_effector_pose.translation[1],
                state.velocity.end_effector_twist.linear[1],
            )
        )
        fr.standin.clock.advance(step_s)
    return np.array(rows)


def test_a_velocity_motion_without_duration_stops_after_one_second(fr) -> None:
    robot = _robot(fr)
    y0 = _y(robot)
    robot.move(fr.CartesianVelocityMotion(fr.Twist([0.0, -0.05, 0.0])))
    assert (y0 - _y(robot)) * 1e3 == pytest.approx(50.0, abs=1e-6)


@pytest.mark.parametrize("duration_ms, factor", [(2400, 0.1), (500, 0.05), (3000, 1.0)])
def test_the_distance_is_speed_times_duration(fr, duration_ms, factor) -> None:
    robot = _robot(fr, factor)
    y0 = _y(robot)
    rows = _sampled(
        robot,
        fr,
        fr.CartesianVelocityMotion(fr.Twist([0.0, 0.05, 0.0]), duration=fr.Duration(duration_ms)),
    )
    t, v = rows[:, 0], rows[:, 2]
    integrated = np.sum(np.diff(t) * (v[1:] + v[:-1]) / 2)  # not from the stand-in's positions
    assert integrated == pytest.approx(0.05 * duration_ms / 1000, rel=1e-3)
    assert _y(robot) - y0 == pytest.approx(0.05 * duration_ms / 1000, rel=1e-9)
    assert rows[:, 2].max() == pytest.approx(0.05)
    # The ramp takes speed / (factor x acceleration limit); the stop ramp starts at the duration
    t_ramp = 0.05 / (factor * robot.translation_acceleration_limit.get())
    assert rows[-1, 0] == pytest.approx(duration_ms / 1000 + t_ramp + 0.05, abs=2e-3)


def test_durations_are_franky_durations(fr) -> None:
    with pytest.raises(TypeError):
        fr.CartesianVelocityMotion(fr.Twist([0.0, 0.05, 0.0]), duration=2.4)
    assert fr.Duration(2400).to_sec() == 2.4


def test_join_motion_times_out_then_ends_and_raises_the_motions_error_once(fr) -> None:
    robot = _robot(fr)
    robot.faults.append(Fault(0.5, "libfranka: Move command aborted: motion aborted by reflex!"))
    robot.move(fr.CartesianVelocityMotion(fr.Twist([0.05, 0.0, 0.0])), asynchronous=True)
    assert robot.join_motion(timeout=0.2) is False and robot.is_in_control
    with pytest.raises(fr.ControlException, match="aborted by reflex"):
        robot.join_motion(timeout=1.0)
    assert robot.join_motion(timeout=0.0) is True and robot.has_errors
    assert robot.state.current_errors.cartesian_reflex
    with pytest.raises(fr.ControlException, match="Reflex"):
        robot.move(fr.CartesianVelocityMotion(fr.Twist([0.05, 0.0, 0.0])))
    robot.recover_from_errors()
    robot.move(fr.CartesianVelocityMotion(fr.Twist([0.05, 0.0, 0.0])))
    assert robot.poll_motion() is True


def test_move_raises_an_error_not_yet_joined(fr) -> None:
    robot = _robot(fr)
    robot.move(fr.CartesianVelocityMotion(fr.Twist([0.05, 0.0, 0.0])), asynchronous=True)
    robot.stop()  # libfranka's stop aborts the motion with a ControlException
    robot.recover_from_errors()
    with pytest.raises(fr.ControlException):
        robot.move(fr.CartesianVelocityStopMotion())


def test_control_types_and_motion_objects_are_checked(fr) -> None:
    robot = _robot(fr)
    motion = fr.CartesianVelocityMotion(fr.Twist([0.05, 0.0, 0.0]))
    with pytest.raises(TypeError):
        motion.add_reaction(
            fr.Reaction(fr.Measure.FORCE_Z > 5.0, fr.CartesianMotion(fr.Affine([0.0, 0.0, 0.01])))
        )
    robot.move(motion, asynchronous=True)
    with pytest.raises(fr.InvalidMotionTypeException):
        robot.move(fr.CartesianMotion(fr.Affine([0.0, 0.0, 0.01]), fr.ReferenceType.Relative))
    with pytest.raises(fr.MotionReuseException):
        robot.move(motion)


def test_a_reaction_replaces_the_motion_and_calls_back(fr) -> None:
    robot = _robot(fr)
    robot.external_force = lambda p: (0.0, 0.0, 10.0 if fr.standin.clock.now() > 0.3 else 0.0)
    fired = []
    motion = fr.CartesianVelocityMotion(fr.Twist([0.05, 0.0, 0.0]), duration=fr.Duration(2000))
    reaction = fr.Reaction(
        (fr.Measure.FORCE_X**2 + fr.Measure.FORCE_Z**2) ** 0.5 > 5.0,
        fr.CartesianVelocityStopMotion(),
    )
    reaction.register_callback(lambda state, rel, abs_: fired.append(rel.to_sec()))
    motion.add_reaction(reaction)
    robot.move(motion)
    assert fired == [pytest.approx(0.301)]
    t_stop = 0.05 / (0.1 * robot.translation_acceleration_limit.get())
    assert fr.standin.clock.now() == pytest.approx(0.301 + t_stop + 0.010, abs=2e-3)
    assert type(robot.moves[-1]).__name__ == "CartesianVelocityStopMotion"


def test_a_relative_pose_motion_moves_in_the_flange_frame_under_the_velocity_limit(fr) -> None:
    robot = _robot(fr, factor=1.0)
    y0, v_max = _y(robot), robot.translation_velocity_limit.get()
    rows = _sampled(
        robot,
        fr,
        fr.CartesianMotion(
            fr.Affine([0.0, 0.1, 0.0]),
            fr.ReferenceType.Relative,
            relative_dynamics_factor=fr.RelativeDynamicsFactor(0.05 / v_max, 0.1, 0.1),
        ),
    )
    # Franka's home flange points down (180 deg about X): flange +Y is base -Y
    assert _y(robot) - y0 == pytest.approx(-0.1, abs=1e-9)
    assert rows[:, 2].min() == pytest.approx(-0.05)


def test_motion_callbacks_see_every_step_and_the_commanded_twist(fr) -> None:
    robot = _robot(fr)
    steps = []
    motion = fr.CartesianVelocityMotion(fr.Twist([0.0, -0.05, 0.0]), duration=fr.Duration(2400))
    motion.register_callback(
        lambda state, dt, rel, abs_, signal: steps.append(signal.O_dP_EE[1] * dt.to_sec())
    )
    robot.move(motion)
    # franky 2.0.0 on franky-sim: -120.00 mm in 2488-2492 steps (bench/franky_sim_check.py)
    assert sum(steps) * 1e3 == pytest.approx(-120.0, abs=0.05) and 2480 <= len(steps) <= 2495


@pytest.mark.parametrize(
    "speed, distance, factor", [(0.05, 0.12, 0.1), (0.02, 0.03, 0.05), (0.1, 0.2, 1.0)]
)
def test_an_absolute_pose_motion_cruises_at_its_velocity_factor_and_ends_on_target(
    fr, speed, distance, factor
) -> None:
    robot = _robot(fr, factor)
    pose = robot.current_cartesian_state.pose.end_effector_pose
    goal = list(pose.translation)
    goal[1] -= distance
    v_max, a_max = (
        robot.translation_velocity_limit.get(),
        robot.translation_acceleration_limit.get(),
    )
    rows = _sampled(
        robot,
        fr,
        fr.CartesianMotion(
            fr.Affine(goal, pose.quaternion),
            fr.ReferenceType.Absolute,
            relative_dynamics_factor=fr.RelativeDynamicsFactor(speed / (v_max * factor), 1.0, 1.0),
        ),
    )
    t, v = rows[:, 0], rows[:, 2]
    integrated = np.sum(np.diff(t) * (v[1:] + v[:-1]) / 2)  # not from the stand-in's positions
    assert integrated == pytest.approx(-distance, rel=1e-3)
    assert _y(robot) == pytest.approx(goal[1], abs=1e-12)  # exactly on target
    # Cruise at the speed: product of factors x the limit; ramps at the robot's factor x 13 m/s^2
    t_ramp = speed / (factor * a_max)
    cruise = (t > t[0] + t_ramp + 0.01) & (t < t[-1] - t_ramp - 0.02)
    assert v[cruise] == pytest.approx(-speed, rel=1e-9) and cruise.sum() > 0.8 * len(t)
    # Time-optimal: distance / speed + one ramp, then the 10 ms franky holds its last waypoint
    assert t[-1] - t[0] == pytest.approx(distance / speed + t_ramp + 0.010, abs=2e-3)


def test_a_short_pose_motion_still_ends_on_target(fr) -> None:
    robot = _robot(fr)
    y0 = _y(robot)
    robot.move(
        fr.CartesianMotion(
            fr.Affine([0.307, y0 - 0.001, 0.487], (1.0, 0.0, 0.0, 0.0)),
            relative_dynamics_factor=fr.RelativeDynamicsFactor(0.6, 1, 1),
        )
    )
    assert _y(robot) - y0 == pytest.approx(-0.001, abs=1e-12)


def test_a_cartesian_stop_motion_brakes_and_returns_to_where_it_took_over(fr) -> None:
    robot = _robot(fr)
    y0 = _y(robot)
    motion = fr.CartesianMotion(
        fr.Affine([0.307, y0 - 0.12, 0.487], (1.0, 0.0, 0.0, 0.0)),
        relative_dynamics_factor=fr.RelativeDynamicsFactor(0.05 / 0.17, 1, 1),
    )
    robot.move(motion, asynchronous=True)
    fr.standin.clock.advance(1.0)
    y_stop = _y(robot)
    with pytest.raises(fr.InvalidMotionTypeException):  # a velocity stop cannot take over
        robot.move(fr.CartesianVelocityStopMotion(), asynchronous=True)
    robot.move(fr.CartesianStopMotion(), asynchronous=True)
    fr.standin.clock.advance(0.02)
    assert _y(robot) < y_stop  # still braking: it overshoots
    assert robot.join_motion(timeout=1.0)
    assert _y(robot) == pytest.approx(y_stop, abs=1e-12)
