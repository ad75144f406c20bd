"""The franky driver on real franky against franky-sim (MuJoCo): prints what the arm did.

Not a test: franky-sim runs franky's 1 kHz control loop in real time. It needs a separate venv:

    python -m venv /tmp/fsim && /tmp/fsim/bin/pip install 'franky-control>=1.0,<3' franky-sim
    PYTHONPATH=.:/tmp/fsim/lib/python3.11/site-packages:$VIRTUAL_ENV/lib/python3.11/site-packages \\
        /tmp/fsim/bin/python bench/franky_sim_check.py

It prints, for a 120 mm pull at 50 mm/s: the integral of the twist franky commanded (what the
test stand-in models), the displacement the simulated arm reports, and the control steps; then
the driver's own pull, a stop mid-move, and close.
"""

from __future__ import annotations

import time
from importlib.metadata import version

import franky
import numpy as np
from franky_sim import SimulationServer
from franky_sim.mujoco_simulator import MujocoSimulator

from softgrip_lab.devices.franka import FrankyArm

SPEED_M_S, DISTANCE_M = 0.05, 0.12


def _pos(robot: franky.Robot) -> np.ndarray:
    return np.array(robot.current_cartesian_state.pose.end_effector_pose.translation)


def commanded_against_measured(host: str) -> None:
    """One velocity motion of distance / speed, its commanded twist integrated step by step."""
    robot = franky.Robot(host, realtime_config=franky.RealtimeConfig.Ignore)
    robot.relative_dynamics_factor = 0.1
    steps: list[np.ndarray] = []
    motion = franky.CartesianVelocityMotion(
        franky.Twist([0.0, -SPEED_M_S, 0.0]),
        duration=franky.Duration(round(1000 * DISTANCE_M / SPEED_M_S)))
    motion.register_callback(lambda state, dt, rel, abs_, signal: steps.append(
        np.array(signal.O_dP_EE[:3]) * dt.to_sec()))
    p0 = _pos(robot)
    robot.move(motion)
    time.sleep(0.5)  # motion callbacks run on franky's callback thread
    print(f"franky-control {version('franky-control')}, franky-sim {version('franky-sim')}")
    print(f"commanded: {np.sum(steps, axis=0)[1] * 1e3:+.2f} mm in {len(steps)} control steps")
    print(f"measured by the sim: {(_pos(robot) - p0)[1] * 1e3:+.2f} mm")


def driver_round_trip(host: str) -> None:
    """The driver's pull, then a stop mid-move, then close."""
    real_robot = franky.Robot
    franky.Robot = lambda h: real_robot(h, realtime_config=franky.RealtimeConfig.Ignore)
    try:
        arm = FrankyArm(host, dynamics_factor=0.1, stop_force_N=20)
    finally:
        franky.Robot = real_robot
    arm.start_move("+Y", SPEED_M_S * 1e3, DISTANCE_M * 1e3)
    t0 = time.monotonic()
    while arm.is_moving():
        time.sleep(0.01)
    print(f"driver pull: {arm.position_mm()[1]:+.2f} mm, {time.monotonic() - t0:.2f} s wall")
    arm.start_move("-Y", SPEED_M_S * 1e3, DISTANCE_M * 1e3)
    time.sleep(1.0)
    arm.stop()
    print(f"driver stop after 1 s: moving {arm.is_moving()}, at {arm.position_mm()[1]:+.2f} mm")
    arm.close()


def main() -> None:
    """Start the simulated FR3 and run both checks."""
    with MujocoSimulator() as sim:
        robot = sim.add_robot()
        with SimulationServer(sim) as server:
            server.run_async()
            commanded_against_measured(robot.hostname)
            driver_round_trip(robot.hostname)


if __name__ == "__main__":
    main()
