"""franky's Cartesian motions and reactions as time profiles of the end effector (see ``__init__``).

Each motion, when the robot starts it, is planned into a :class:`Profile`: straight segments of
constant acceleration, from the state the arm is in. Ramps use the acceleration limit times the
dynamics factors in force; franky's Ruckig profile is also jerk-limited, which rounds the corners
of a ramp but keeps it symmetric, so the distances below are the same.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from softgrip_lab.testing.franky_standin._conditions import Condition
from softgrip_lab.testing.franky_standin._values import (
    Affine,
    Duration,
    ReferenceType,
    RelativeDynamicsFactor,
    Twist,
    Vec3,
)

ZERO: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Segment:
    """Constant acceleration ``a`` from ``t0`` to ``t1``, starting at ``p0`` with ``v0``."""

    t0: float
    t1: float
    p0: Vec3
    v0: Vec3
    a: Vec3

    def at(self, t: float) -> tuple[Vec3, Vec3]:
        """Position and velocity at time ``t`` (clamped to the segment)."""
        dt = min(max(t - self.t0, 0.0), self.t1 - self.t0)
        p = tuple(p + v * dt + 0.5 * a * dt * dt for p, v, a in zip(self.p0, self.v0, self.a))
        v = tuple(v + a * dt for v, a in zip(self.v0, self.a))
        return p, v  # type: ignore[return-value]


class Profile:
    """A motion's plan: segments one after another from ``t0``."""

    def __init__(self, t0: float, p0: Vec3, v0: Vec3) -> None:
        self.t_end, self._p, self._v = t0, p0, v0
        self.segments: list[Segment] = []

    def _add(self, duration: float, a: Vec3) -> None:
        if duration <= 0.0:
            return
        seg = Segment(self.t_end, self.t_end + duration, self._p, self._v, a)
        self.segments.append(seg)
        self.t_end = seg.t1
        self._p, self._v = seg.at(seg.t1)

    def ramp_to(self, target: Vec3, accel: float, until: float | None = None) -> None:
        """Change the velocity to ``target`` at ``accel`` (m/s^2), cut short at time ``until``."""
        dv = tuple(t - v for t, v in zip(target, self._v))
        size = math.sqrt(sum(d * d for d in dv))
        if size == 0.0:
            return
        duration = size / accel
        if until is not None:
            duration = min(duration, until - self.t_end)
        self._add(duration, tuple(d / size * accel for d in dv))  # type: ignore[arg-type]

    def hold(self, duration: float) -> None:
        """Keep the present velocity for ``duration`` s."""
        self._add(duration, ZERO)

    def state(self, t: float) -> tuple[Vec3, Vec3]:
        """Position and velocity at ``t``; after the end, where the plan left the arm."""
        for seg in self.segments:
            if t <= seg.t1:
                return seg.at(t)
        return self._p, self._v


@dataclass(frozen=True)
class Limits:
    """What a motion is planned with: the robot's limits times every dynamics factor."""

    velocity: float
    acceleration: float
    pose: Affine


class Motion:
    """The common part of franky's motions: reactions, callbacks, single use (franky 2.0)."""

    control = ""

    def __init__(self, relative_dynamics_factor: Any = 1.0) -> None:
        self.relative_dynamics_factor = RelativeDynamicsFactor.of(relative_dynamics_factor)
        self._reactions: list[Reaction] = []
        self.callbacks: list[Callable[..., None]] = []
        self.started = False

    @property
    def reactions(self) -> list[Reaction]:
        """The reactions, in the order they are checked."""
        return list(self._reactions)

    def add_reaction(self, reaction: Reaction) -> None:
        """Attach a reaction; its motion must use this motion's control signal type."""
        if not isinstance(reaction, Reaction) or reaction.control != self.control:
            raise TypeError(
                "add_reaction(): incompatible function arguments (a reaction of the "
                f"same control signal type, {self.control}, is needed)"
            )
        self._reactions.append(reaction)

    def register_callback(self, callback: Callable[..., None]) -> None:
        """Called every control step with (robot_state, time_step, rel_time, abs_time, signal)."""
        self.callbacks.append(callback)

    def plan(self, t0: float, p0: Vec3, v0: Vec3, limits: Limits) -> Profile:
        """The profile this motion follows when started at ``t0`` in state (p0, v0)."""
        raise NotImplementedError


class CartesianVelocityMotion(Motion):
    """Accelerate to ``target``, hold it, and ``duration`` after the start ramp down to zero and
    hold zero for 50 ms (franky 1.0-2.0: waypoint 1 has hold_target_duration = max_total_duration
    = duration; waypoint 2 is a zero twist held 50 ms). Default duration: 1 s."""

    control = "cartesian_velocity"

    def __init__(
        self,
        target: Twist,
        duration: Duration = Duration(1000),  # noqa: B008 (franky's own signature: 1 s)
        relative_dynamics_factor: Any = 1.0,
        ee_frame: Affine | None = None,
    ) -> None:
        if not isinstance(duration, Duration):  # the binding converts nothing to franka::Duration
            raise TypeError(
                f"CartesianVelocityMotion(): duration must be a franky.Duration, "
                f"not {type(duration).__name__}"
            )
        super().__init__(relative_dynamics_factor)
        self.target, self.duration = target, duration

    def plan(self, t0: float, p0: Vec3, v0: Vec3, limits: Limits) -> Profile:
        """Ramp up (cut at ``duration``), hold until ``duration``, ramp down, 50 ms at zero."""
        prof, end = Profile(t0, p0, v0), t0 + self.duration.to_sec()
        prof.ramp_to(self.target.linear, limits.acceleration, until=end)
        prof.hold(end - prof.t_end)
        prof.ramp_to(ZERO, limits.acceleration)
        prof.hold(0.050)
        return prof


class CartesianVelocityStopMotion(Motion):
    """Ramp the Cartesian velocity down to zero, then end."""

    control = "cartesian_velocity"

    def plan(self, t0: float, p0: Vec3, v0: Vec3, limits: Limits) -> Profile:
        """One ramp to zero and the 10 ms cool-down franky keeps after its last waypoint."""
        prof = Profile(t0, p0, v0)
        prof.ramp_to(ZERO, limits.acceleration)
        prof.hold(0.010)
        return prof


def line_to(prof: Profile, goal: Vec3, limits: Limits) -> None:
    """Append a rest-to-rest straight line to ``goal``: franky's Ruckig trajectory, time-optimal
    under the velocity and acceleration limits (a trapezoid of speed, or a triangle when the line
    is too short to reach the velocity limit), then the 10 ms franky holds a last waypoint.
    Ruckig limits each axis and synchronises them; for a line along one axis that is the same."""
    p0 = prof.state(prof.t_end)[0]
    d = tuple(g - p for g, p in zip(goal, p0))
    length = math.sqrt(sum(c * c for c in d))
    if length > 0.0:
        peak = min(limits.velocity, math.sqrt(length * limits.acceleration))
        cruise = (length - peak * peak / limits.acceleration) / peak
        prof.ramp_to(tuple(c / length * peak for c in d), limits.acceleration)  # type: ignore[arg-type]
        prof.hold(cruise)
        prof.ramp_to(ZERO, limits.acceleration)
    prof.hold(0.010)


class CartesianMotion(Motion):
    """Move to a pose along a straight line, time-optimal under the velocity and acceleration
    limits times the product of the robot's and the motion's dynamics factors, so the velocity
    factor sets the cruise speed (``PositionWaypointMotion::setInputLimits``). A relative target
    is applied in the end-effector frame (``pose * target``), so its direction turns with the
    flange; orientation targets are not modelled (kept as they are)."""

    control = "cartesian_pose"

    def __init__(
        self,
        target: Affine,
        reference_type: ReferenceType = ReferenceType.Absolute,
        relative_dynamics_factor: Any = 1.0,
        return_when_finished: bool = True,
    ) -> None:
        if not isinstance(target, Affine):
            raise TypeError(
                f"CartesianMotion(): target must be a franky.Affine (or a "
                f"CartesianState), not {type(target).__name__}"
            )
        super().__init__(relative_dynamics_factor)
        self.target, self.reference_type = target, reference_type

    def plan(self, t0: float, p0: Vec3, v0: Vec3, limits: Limits) -> Profile:
        """The line to the target, from rest."""
        if any(v0):
            raise NotImplementedError("franky stand-in: pose motions start from rest only")
        goal = self.target
        if self.reference_type is ReferenceType.Relative:
            goal = limits.pose * self.target
        prof = Profile(t0, p0, v0)
        line_to(prof, goal.translation, limits)
        return prof


class CartesianStopMotion(Motion):
    """franky's ``StopMotion<CartesianPose>``: a waypoint motion to the zero relative pose, held
    50 ms. franky takes the pose commanded when the stop starts as the target, so a moving arm
    brakes, overshoots by the braking distance, and comes back to that pose."""

    control = "cartesian_pose"

    def plan(self, t0: float, p0: Vec3, v0: Vec3, limits: Limits) -> Profile:
        """Brake at the acceleration limit, return along the line to ``p0``, hold 50 ms."""
        prof = Profile(t0, p0, v0)
        prof.ramp_to(ZERO, limits.acceleration)
        line_to(prof, p0, limits)
        prof.hold(0.050)
        return prof


class Reaction:
    """A condition and the motion that replaces the running one when it holds (same control type).

    Callbacks get (robot_state, rel_time, abs_time) and run later, outside the control loop."""

    def __init__(self, condition: Any, motion: Motion | None = None) -> None:
        if not isinstance(motion, Motion):
            raise TypeError(f"Unknown motion type {type(motion)}.")
        self.condition, self.motion = Condition.of(condition), motion
        self.control = motion.control
        self.callbacks: list[Callable[..., None]] = []

    def register_callback(self, callback: Callable[..., None]) -> None:
        """Called (not in real time) when the condition fired."""
        self.callbacks.append(callback)
