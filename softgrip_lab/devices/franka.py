"""Franka Research 3 arm through franky-control (optional extra ``[franka]``), imported lazily.

NOT RUN ON A REAL ARM: tested against :mod:`softgrip_lab.testing.franky_standin`, a stand-in
written from franky's documents. The calls below were checked against franky-control 1.0.0,
1.1.4 and 2.0.0 (bindings, guide and source of TimSchneider42/franky at those tags); velocity
motions with a duration first appear in 1.0.0, hence the pin ``franky-control>=1.0,<3``.

A pull is one :class:`franky.CartesianVelocityMotion` whose ``duration`` is distance / speed.
franky holds a velocity motion's twist only for its duration (default 1 s: "After 1000ms, stop
the robot again", guide "Trajectory Control"); from 1.0.0 to 2.0.0 the hold ends ``duration``
after the start and the stop ramp mirrors the start ramp, so the arm covers speed x duration
(franky 2.0.0 on franky-sim commands 120.00 mm for 120 mm at 50 mm/s; the simulated arm tracks
it to 112.2 mm, which the rig would flag as an unexpected stop: ``bench/franky_sim_check.py``).
Why this rather than a relative :class:`franky.CartesianMotion` under a velocity limit:

* the pull speed is the experiment's variable; a twist commands it in m/s whatever the
  dynamics factor (which only shapes the ramps), while a pose motion reaches it only as the
  translation velocity limit times three multiplied dynamics factors;
* franky documents a relative pose target in the end-effector frame, and our axes are the
  base frame's.

A move shorter than the start ramp (speed / (dynamics_factor x the translation acceleration
limit, 13 m/s^2 on an FR3): 38 ms at 50 mm/s and 0.1) is cut short by franky; the rig then
reports an unexpected stop.

No worker thread follows the move: :meth:`FrankyArm.is_moving` asks franky
(``join_motion(timeout=0)``), which re-raises the exception a motion ended with, so a reflex or
any arm error becomes a :class:`DeviceError` with libfranka's own message as soon as it happens,
and a move that ends short ends ``is_moving`` at once. With ``stop_force_N`` a franky reaction
replaces the motion by a stop motion when the force in the XY plane exceeds it; the reaction's
callback marks the move (franky runs callbacks later, on another thread, so a move that ended
short waits up to ``reaction_grace_s`` for it), and ``is_moving`` reports it.
:meth:`FrankyArm.stop` takes over with a :class:`franky.CartesianVelocityStopMotion`
(``Robot.stop()`` would abort the motion with a ControlException) and waits for it. Rig file::

    arm: {driver: franky, host: 172.16.0.2, dynamics_factor: 0.1, stop_force_N: 20}
"""

from __future__ import annotations

import importlib
import threading
from dataclasses import dataclass
from typing import Any

from softgrip_lab.devices.registry import register_driver
from softgrip_lab.errors import ConfigError, DeviceError

AXES = {"+X": (0, 1.0), "-X": (0, -1.0), "+Y": (1, 1.0), "-Y": (1, -1.0), "+Z": (2, 1.0), "-Z": (2, -1.0)}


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
    """The :class:`~softgrip_lab.devices.interfaces.Arm` on a Franka through franky."""

    def __init__(self, host: str, dynamics_factor: float = 0.1, stop_force_N: float | None = None,
                 stop_timeout_s: float = 2.0, reaction_grace_s: float = 0.5) -> None:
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

    def _motion(self, axis: str, speed_mm_s: float,
                distance_mm: float) -> tuple[Any, threading.Event]:
        index, sign = AXES[axis]
        linear = [0.0, 0.0, 0.0]
        linear[index] = sign * speed_mm_s / 1000.0
        duration = self._fr.Duration(max(1, round(1000.0 * distance_mm / speed_mm_s)))  # ms
        motion = self._fr.CartesianVelocityMotion(self._fr.Twist(linear, [0.0, 0.0, 0.0]),
                                                  duration=duration)
        reacted = threading.Event()
        if self._stop_force_N is not None:
            force = self._fr.Measure.FORCE_X ** 2 + self._fr.Measure.FORCE_Y ** 2
            reaction = self._fr.Reaction(force > self._stop_force_N ** 2,
                                         self._fr.CartesianVelocityStopMotion())
            reaction.register_callback(lambda *_: reacted.set())
            motion.add_reaction(reaction)
        return motion, reacted

    def start_move(self, axis: str, speed_mm_s: float, distance_mm: float) -> None:
        """Start the move; it ends by itself after distance / speed."""
        if axis not in AXES:
            raise ConfigError(f"arm: unknown axis {axis!r}; one of {', '.join(AXES)}")
        if not (speed_mm_s > 0 and distance_mm > 0):
            raise ConfigError(f"arm: speed_mm_s = {speed_mm_s:g} mm/s and distance_mm = "
                              f"{distance_mm:g} mm must both be > 0")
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
        if move.reacted.is_set() or (done < 0.99 * move.distance_mm
                                     and move.reacted.wait(self._reaction_grace_s)):
            raise DeviceError(
                f"franka: force-limit reaction: the force on the arm exceeded stop_force_N = "
                f"{self._stop_force_N:g} N; the arm stopped after {done:.1f} of "
                f"{move.distance_mm:g} mm")

    def stop(self) -> None:
        """Stop at once (a planned deceleration) and wait until the arm stands still."""
        if self._move is None:
            return
        self._move = None
        robot = self._arm()
        try:
            if robot.join_motion(timeout=0.0):
                return
            robot.move(self._fr.CartesianVelocityStopMotion(), asynchronous=True)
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
def franky_arm(spec: dict[str, Any], env: Any) -> FrankyArm:
    """Factory for rig files: ``arm: {driver: franky, host: ..., dynamics_factor, stop_force_N}``."""
    if "host" not in spec:
        raise ConfigError("devices.arm (franky): missing 'host' (the FCI IP address of the arm)")
    return FrankyArm(str(spec["host"]), float(spec.get("dynamics_factor", 0.1)),
                     spec.get("stop_force_N"))
