"""The franky driver on real franky against franky-sim (MuJoCo): prints what the arm did.

Not a test: franky-sim runs franky's 1 kHz control loop in real time. It needs a separate venv:

    python -m venv /tmp/fsim && /tmp/fsim/bin/pip install 'franky-control>=1.0,<3' franky-sim
    PYTHONPATH=.:/tmp/fsim/lib/python3.11/site-packages:$VIRTUAL_ENV/lib/python3.11/site-packages \\
        /tmp/fsim/bin/python bench/franky_sim_check.py

It prints, for a 120 mm pull at 50 mm/s: first the old driver's way (one velocity motion of
distance / speed), the integral of the twist franky commanded and the displacement the simulated
arm reports; then the driver's own pull (an absolute pose motion), its distance against
SupervisedArm's tolerance, its cruise speed and off-axis drift; then a stop mid-move, and close.

Measured (franky-control 2.0.0, franky-sim 1.0.4, dynamics_factor 0.1, a loaded 2-core machine):

* velocity motion: commanded 120.00 mm, the simulated arm moved 112.2 mm (short by 7.8 mm, more
  than SupervisedArm's 1.2 mm: "unexpected stop");
* the driver's pose motion (an absolute ``CartesianMotion``), 4 runs at load averages 2.2-2.9:
  **119.997-120.00 mm** (within SupervisedArm's max(0.5 mm, 1 %) = 1.2 mm), cruise
  **50.01-50.02 mm/s** (least squares over the middle 80 % of the distance, on the arm's clock),
  off-axis drift 0.04 mm (was ~0.7 mm), 2.8-3.9 s wall for 2.45 s of robot time; the stop
  mid-move ends with the arm standing (``moving False``), and franky accepts the
  ``CartesianStopMotion`` reaction and stop.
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
        duration=franky.Duration(round(1000 * DISTANCE_M / SPEED_M_S)),
    )
    motion.register_callback(
        lambda state, dt, rel, abs_, signal: steps.append(
            np.array(signal.O_dP_EE[:3]) * dt.to_sec()
        )
    )
    p0 = _pos(robot)
    robot.move(motion)
    time.sleep(0.5)  # motion callbacks run on franky's callback thread
    print(f"franky-control {version('franky-control')}, franky-sim {version('franky-sim')}")
    print(f"commanded: {np.sum(steps, axis=0)[1] * 1e3:+.2f} mm in {len(steps)} control steps")
    print(f"measured by the sim: {(_pos(robot) - p0)[1] * 1e3:+.2f} mm")


def _robot_time(arm: FrankyArm) -> float:
    """The arm's own clock (libfranka's RobotState.time), not the wall's: the simulator may run
    slower than real time on a busy machine."""
    return float(arm._robot.state.time.to_sec())  # a bench may peek at the arm


def _cruise(samples: list[tuple[float, np.ndarray]]) -> tuple[float, float]:
    """Least-squares speed (mm/s) over the middle 80 % of the pull's distance, and the largest
    off-axis drift (mm)."""
    t = np.array([s[0] for s in samples])
    p = np.array([s[1] for s in samples])
    y = p[:, 1]
    mid = (y > y[0] + 0.1 * (y[-1] - y[0])) & (y < y[0] + 0.9 * (y[-1] - y[0]))
    speed = np.polyfit(t[mid], y[mid], 1)[0]
    return float(speed), float(np.abs(p[:, [0, 2]] - p[0, [0, 2]]).max())


def driver_round_trip(host: str) -> None:
    """The driver's pull (distance, cruise speed, drift, SupervisedArm's verdict), then a stop
    mid-move, then close."""
    real_robot = franky.Robot
    franky.Robot = lambda h: real_robot(h, realtime_config=franky.RealtimeConfig.Ignore)
    try:
        arm = FrankyArm(host, dynamics_factor=0.1, stop_force_N=20)
    finally:
        franky.Robot = real_robot
    distance_mm = DISTANCE_M * 1e3
    arm.start_move("+Y", SPEED_M_S * 1e3, distance_mm)
    t0 = time.monotonic()
    samples = [(_robot_time(arm), np.array(arm.position_mm()))]
    while arm.is_moving():
        time.sleep(0.01)
        samples.append((_robot_time(arm), np.array(arm.position_mm())))
    done = arm.position_mm()[1]
    speed, drift = _cruise(samples)
    tolerance = max(0.5, 0.01 * distance_mm)  # SupervisedArm's (engine/rig.py)
    verdict = "ok" if abs(done - distance_mm) <= tolerance else "unexpected stop"
    print(
        f"driver pull: {done:+.3f} mm ({verdict} within {tolerance:g} mm), cruise "
        f"{speed:.2f} mm/s, off-axis drift {drift:.2f} mm, {time.monotonic() - t0:.2f} s wall"
    )
    arm.start_move("-Y", SPEED_M_S * 1e3, distance_mm)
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
