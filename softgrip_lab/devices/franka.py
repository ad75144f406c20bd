"""Franka Research 3 arm through franky-control (optional extra ``[franka]``), imported lazily.

NOT RUN ON A REAL ARM: tested against :mod:`softgrip_lab.testing.franky_standin`, a stand-in
written from franky's documents. The calls below were checked against franky-control 1.0.0,
1.1.4 and 2.0.0 (bindings, guide and source of TimSchneider42/franky at those tags): the
absolute ``CartesianMotion`` with its own ``RelativeDynamicsFactor(velocity, acceleration, jerk)``,
``CartesianStopMotion``, ``translation_velocity_limit`` and the reactions are the same in all
three, hence the pin ``franky-control>=1.0,<3``.

A pull is one absolute :class:`franky.CartesianMotion` (``ReferenceType.Absolute``) to the pose
the arm stands at plus the displacement along the axis, in the base frame, orientation kept.
Its speed is set by the motion's ``relative_dynamics_factor``: velocity factor = speed /
(``translation_velocity_limit`` x the robot's velocity factor), acceleration and jerk factors 1,
so franky's Ruckig profile cruises at exactly the pull speed (franky multiplies the waypoint's,
the motion's and the robot's factors: ``PositionWaypointMotion::setInputLimits``; the limit is
1.7 m/s on an FR3, 3 on a Panda) and ramps with the robot's dynamics factor. Why this rather
than the :class:`franky.CartesianVelocityMotion` of distance / speed used before:

* a pose target ends where it was asked to: franky's controller servoes to the target pose, so
  tracking lag does not eat into the distance. With the velocity motion franky 2.0.0 commanded
  120.00 mm but franky-sim's arm moved 112.2 mm (x and z drifting ~0.7 mm), which the rig's
  SupervisedArm flags as an unexpected stop; this driver's pose motion reaches 119.997-120.00 mm
  cruising at 50.01-50.02 mm/s, x and z within 0.04 mm (``bench/franky_sim_check.py``);
* the speed is still the commanded constant over all but the ramps (38 ms each at 50 mm/s and
  the default dynamics factor 0.1), since Ruckig cruises at its velocity limit;
* the target is absolute in the base frame, our axes' frame (franky applies a relative
  Cartesian target in the end-effector frame, which turns with the flange);
* a move too short to reach the speed still ends at its distance (a triangular profile), where
  a velocity motion shorter than its ramp was cut short;
* keeping the velocity motion and closing the loop with a correction for the remainder would
  need a pose motion after a velocity one: franky refuses a control-type change while a motion
  runs, so the arm would stop, then creep the last ~8 mm with two more ramps, off the pull speed.

A pull faster than the arm may go under its dynamics factor is refused before anything moves.

No worker thread follows the move: :meth:`FrankyArm.is_moving` asks franky
(``join_motion(timeout=0)``), which re-raises the exception a motion ended with, so a reflex or
any arm error becomes a :class:`DeviceError` with libfranka's own message as soon as it happens,
and a move that ends short ends ``is_moving`` at once. With ``stop_force_N`` a franky reaction
replaces the motion by a stop motion when the force in the XY plane exceeds it; the reaction's
callback marks the move (franky runs callbacks later, on another thread, so a move that ended
short waits up to ``reaction_grace_s`` for it), and ``is_moving`` reports it.
:meth:`FrankyArm.stop` takes over with a :class:`franky.CartesianStopMotion`
(``Robot.stop()`` would abort the motion with a ControlException) and waits for it; franky's
pose stop targets the pose commanded when it took over, so the arm brakes past it by the
braking distance (about 1 mm at 50 mm/s and 0.1) and settles back on it. Rig file::

    arm: {driver: franky, host: 172.16.0.2, dynamics_factor: 0.1, stop_force_N: 20}
"""

from __future__ import annotations

import importlib
import threading
from dataclasses import dataclass
from typing import Any

from softgrip_lab.core.errors import ConfigError, DeviceError
from softgrip_lab.devices.driver_registry import DriverEnv, register_driver

AXES = {
    "+X": (0, 1.0),
    "-X": (0, -1.0),
    "+Y": (1, 1.0),
    "-Y": (1, -1.0),
    "+Z": (2, 1.0),
    "-Z": (2, -1.0),
}


def import_franky() -> Any:
    """The franky module, or a clear message on how to get it."""
    try:
        return importlib.import_module("franky")
    except ImportError as exc:
        raise ConfigError(
            "devices.arm: driver 'franky' needs franky-control: pip install 'softgrip-lab[franka]' "
            "(on the PC wired to the arm, with a real-time kernel)"
        ) from exc


@dataclass
class _Move:
    """The move under way: where it started, along which axis, how far, and whether the
    force-limit reaction fired (set from franky's callback thread)."""

    start: tuple[float, float, float]
    index: int
    sign: float
    distance_mm: float
    reacted: threading.Event

    def done_mm(self, now: tuple[float, float, float]) -> float:
        """Distance covered along the axis (mm)."""
        return self.sign * (now[self.index] - self.start[self.index])


class FrankyArm:
    """The :class:`~softgrip_lab.core.interfaces.Arm` on a Franka through franky."""

    def __init__(
        self,
        host: str,
        dynamics_factor: float = 0.1,
        stop_force_N: float | None = None,
        stop_timeout_s: float = 2.0,
        reaction_grace_s: float = 0.5,
    ) -> None:
        self._fr = import_franky()
        try:
            self._robot: Any = self._fr.Robot(host)
            self._robot.recover_from_errors()
            self._robot.relative_dynamics_factor = dynamics_factor
        except Exception as exc:  # libfranka raises its own types; convert once, here
            raise DeviceError(f"franka at {host}: cannot connect: {exc}") from exc
        self._stop_force_N, self._stop_timeout_s = stop_force_N, stop_timeout_s
        self._reaction_grace_s = reaction_grace_s  # franky runs reaction callbacks later
        self._move: _Move | None = None
        self._origin = self._translation()

    def _arm(self) -> Any:
        if self._robot is None:
            raise DeviceError("franka: the arm was closed")
        return self._robot

    def _translation(self) -> tuple[float, float, float]:
        try:
            t = self._arm().current_cartesian_state.pose.end_effector_pose.translation
        except DeviceError:
            raise
        except Exception as exc:
            raise DeviceError(f"franka: cannot read the pose: {exc}") from exc
        return (float(t[0]), float(t[1]), float(t[2]))

    def position_mm(self) -> tuple[float, float, float]:
        """Displacement of the end effector since the driver connected (mm, base frame)."""
        now = self._translation()
        return tuple(1000.0 * (a - b) for a, b in zip(now, self._origin))  # type: ignore[return-value]

    def _speed_factor(self, speed_mm_s: float) -> Any:
        """The motion's dynamics factor that makes Ruckig cruise at ``speed_mm_s``."""
        robot = self._arm()
        try:
            limit_m_s = float(robot.translation_velocity_limit.get())
            robot_factor = float(robot.relative_dynamics_factor.velocity)
        except Exception as exc:
            raise DeviceError(f"franka: cannot read the velocity limit: {exc}") from exc
        top_mm_s = 1000.0 * limit_m_s * robot_factor
        if speed_mm_s > top_mm_s:
            raise ConfigError(
                f"arm: speed_mm_s = {speed_mm_s:g} mm/s exceeds the limit of {top_mm_s:g} mm/s "
                f"(translation velocity limit {limit_m_s:g} m/s x dynamics_factor "
                f"{robot_factor:g})"
            )
        return self._fr.RelativeDynamicsFactor(speed_mm_s / top_mm_s, 1.0, 1.0)

    def _motion(
        self, axis: str, speed_mm_s: float, distance_mm: float
    ) -> tuple[Any, threading.Event]:
        index, sign = AXES[axis]
        factor = self._speed_factor(speed_mm_s)
        try:
            pose = self._arm().current_cartesian_state.pose.end_effector_pose
            goal = [float(c) for c in pose.translation]
            quaternion = [float(c) for c in pose.quaternion]
        except Exception as exc:
            raise DeviceError(f"franka: cannot read the pose: {exc}") from exc
        goal[index] += sign * distance_mm / 1000.0
        motion = self._fr.CartesianMotion(
            self._fr.Affine(goal, quaternion),
            self._fr.ReferenceType.Absolute,
            relative_dynamics_factor=factor,
        )
        reacted = threading.Event()
        if self._stop_force_N is not None:
            force = self._fr.Measure.FORCE_X**2 + self._fr.Measure.FORCE_Y**2
            reaction = self._fr.Reaction(
                force > self._stop_force_N**2, self._fr.CartesianStopMotion()
            )
            reaction.register_callback(lambda *_: reacted.set())
            motion.add_reaction(reaction)
        return motion, reacted

    def start_move(self, axis: str, speed_mm_s: float, distance_mm: float) -> None:
        """Start the move; it ends by itself at the distance, cruising at the speed."""
        if axis not in AXES:
            raise ConfigError(f"arm: unknown axis {axis!r}; one of {', '.join(AXES)}")
        if not (speed_mm_s > 0 and distance_mm > 0):
            raise ConfigError(
                f"arm: speed_mm_s = {speed_mm_s:g} mm/s and distance_mm = "
                f"{distance_mm:g} mm must both be > 0"
            )
        self.stop()
        motion, reacted = self._motion(axis, speed_mm_s, distance_mm)
        start = self.position_mm()
        try:
            self._arm().move(motion, asynchronous=True)
        except Exception as exc:
            raise DeviceError(f"franka: move refused: {exc}") from exc
        self._move = _Move(start, *AXES[axis], distance_mm, reacted)

    def is_moving(self) -> bool:
        """True while franky runs the move; an arm error or the force-limit reaction raises."""
        move = self._move
        if move is None:
            return False
        try:
            finished = self._arm().join_motion(timeout=0.0)
        except Exception as exc:
            self._move = None
            raise DeviceError(f"franka: the arm aborted the move: {exc}") from exc
        if not finished:
            return True
        self._move = None
        self._raise_if_reacted(move)
        return False

    def _raise_if_reacted(self, move: _Move) -> None:
        if self._stop_force_N is None:
            return
        done = move.done_mm(self.position_mm())
        # A short move without the mark may be a callback still queued: give it a moment
        if move.reacted.is_set() or (
            done < 0.99 * move.distance_mm and move.reacted.wait(self._reaction_grace_s)
        ):
            raise DeviceError(
                f"franka: force-limit reaction: the force on the arm exceeded stop_force_N = "
                f"{self._stop_force_N:g} N; the arm stopped after {done:.1f} of "
                f"{move.distance_mm:g} mm"
            )

    def stop(self) -> None:
        """Stop at once (a planned deceleration) and wait until the arm stands still."""
        if self._move is None:
            return
        self._move = None
        robot = self._arm()
        try:
            if robot.join_motion(timeout=0.0):
                return
            robot.move(self._fr.CartesianStopMotion(), asynchronous=True)
            stopped = robot.join_motion(timeout=self._stop_timeout_s)
        except Exception as exc:
            raise DeviceError(f"franka: stopping the arm: {exc}") from exc
        if not stopped:
            raise DeviceError(f"franka: the arm did not stop within {self._stop_timeout_s:g} s")

    def close(self) -> None:
        """Stop the arm and release it (franky closes the connection with the Robot object)."""
        if self._robot is None:
            return
        try:
            self.stop()
        finally:
            self._robot = None


@register_driver("arm", "franky")
def franky_arm(spec: dict[str, Any], env: DriverEnv) -> FrankyArm:
    """Rig-file factory: ``arm: {driver: franky, host: ..., dynamics_factor, stop_force_N}``."""
    if "host" not in spec:
        raise ConfigError("devices.arm (franky): missing 'host' (the FCI IP address of the arm)")
    return FrankyArm(
        str(spec["host"]), float(spec.get("dynamics_factor", 0.1)), spec.get("stop_force_N")
    )
