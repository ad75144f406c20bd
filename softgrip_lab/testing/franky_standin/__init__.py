"""A stand-in for the ``franky`` module (franky-control 1.0.0 to 2.0.0), written from franky's
documents, not from our driver: the guide pages "Trajectory Control", "Real-Time Motions",
"Reactions", "Executing Motions" and "Robot", the Python bindings' docstrings, and where those are
silent, franky's source (tags v1.0.0, v1.1.4, v2.0.0 of TimSchneider42/franky).

What it models, on a virtual clock that only moves when a test advances it or a call blocks:

* ``CartesianVelocityMotion(target, duration=Duration(1000))`` accelerates to the target twist,
  holds it, and ``duration`` after its start ramps down to zero ("After 1000ms, stop the robot
  again"), then holds zero for 50 ms and ends. Without a duration it stops after 1 s.
* ``CartesianVelocityStopMotion`` ramps down and ends. ``CartesianMotion`` goes to a pose
  (absolute, or relative in the end-effector frame) along a time-optimal, rest-to-rest line
  (Ruckig's profile without the jerk rounding) under the velocity and acceleration limits times
  the product of the robot's and the motion's ``relative_dynamics_factor``, so its velocity
  factor sets the cruise speed; it reaches the target exactly and holds it 10 ms.
  ``CartesianStopMotion`` brakes and returns to the pose where it took over (franky's zero
  relative waypoint), held 50 ms. The limits are an FR3's (1.7 m/s, 13 m/s^2). Motion callbacks
  get the control signal: the commanded twist as ``signal.O_dP_EE`` for a velocity motion, the
  commanded pose as ``signal.O_T_EE`` (an ``Affine``) for a pose motion.
* ``Robot.move(motion, asynchronous=True)`` returns at once; a new motion of the same control
  type takes over a running one, another type raises ``InvalidMotionTypeException``; a motion
  object runs once (``MotionReuseException``).
* ``Robot.join_motion(timeout)`` returns True once the motion ended, False on timeout, and raises
  the exception the motion ended with (e.g. ``ControlException`` on a reflex) once; ``move``
  raises a stored exception too. After a reflex the arm refuses moves until
  ``recover_from_errors()``. ``Robot.stop()`` aborts the motion with a ``ControlException``.
* Reactions (``Reaction(Measure.FORCE_X ** 2 + ... > limit, motion)``) are checked every 1 ms
  tick; the first that fires replaces the motion. Their callbacks run later, outside the loop.

Use :func:`make_franky` and put the module in ``sys.modules["franky"]``; its ``standin``
attribute is the :class:`Standin` (clock, robots created, faults, connection error).
"""

from __future__ import annotations

import types

from softgrip_lab.testing.franky_standin import _values
from softgrip_lab.testing.franky_standin._conditions import Condition, Measure
from softgrip_lab.testing.franky_standin._motions import (
    CartesianMotion,
    CartesianStopMotion,
    CartesianVelocityMotion,
    CartesianVelocityStopMotion,
    Reaction,
)
from softgrip_lab.testing.franky_standin._robot import Errors, Fault, Robot, Standin, VirtualClock

__all__ = ["Fault", "Standin", "VirtualClock", "make_franky"]

_EXPORTS = {
    "Condition": Condition,
    "Measure": Measure,
    "Reaction": Reaction,
    "Errors": Errors,
    "CartesianMotion": CartesianMotion,
    "CartesianStopMotion": CartesianStopMotion,
    "CartesianVelocityMotion": CartesianVelocityMotion,
    "CartesianVelocityStopMotion": CartesianVelocityStopMotion,
    **{
        name: getattr(_values, name)
        for name in (
            "Exception",
            "ControlException",
            "CommandException",
            "NetworkException",
            "InvalidMotionTypeException",
            "MotionReuseException",
            "Duration",
            "RelativeDynamicsFactor",
            "ReferenceType",
            "Twist",
            "Affine",
        )
    },
}


def make_franky(standin: Standin | None = None) -> types.ModuleType:
    """A fresh ``franky`` module whose robots live on ``standin``'s clock."""
    standin = standin or Standin()
    module = types.ModuleType("franky", "franky stand-in (softgrip_lab.testing.franky_standin)")
    module.__dict__.update(_EXPORTS)
    module.Robot = type("Robot", (Robot,), {"standin": standin})  # type: ignore[attr-defined]
    module.standin = standin  # type: ignore[attr-defined]
    return module
