"""``franky.Robot`` on a virtual clock: a 1 kHz control loop run lazily up to the clock's time."""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

from softgrip_lab.testing.franky_standin._motions import Limits, Motion, Profile
from softgrip_lab.testing.franky_standin._values import (
    Affine,
    ControlException,
    Duration,
    DynamicsLimit,
    InvalidMotionTypeException,
    MotionReuseException,
    NetworkException,
    RelativeDynamicsFactor,
    Twist,
    Vec3,
)

TICK_US = 1000  # franky's control rate: 1 kHz
# Franka's home pose: the flange points down (180 deg about X)
HOME = Affine((0.307, 0.0, 0.487), (1.0, 0.0, 0.0, 0.0))


class VirtualClock:
    """The stand-in's time (integer microseconds); only ``advance`` and blocking calls move it."""

    def __init__(self) -> None:
        self.now_us = 0
        self._lock = threading.Lock()

    def now(self) -> float:
        """Seconds since the clock started."""
        return self.now_us / 1e6

    def advance(self, seconds: float) -> None:
        """Let ``seconds`` of robot time pass."""
        with self._lock:
            self.now_us += round(seconds * 1e6)


@dataclass
class Fault:
    """An arm error the control loop raises at ``at_s`` (clock time): libfranka's message."""

    at_s: float
    message: str
    errors: tuple[str, ...] = ("cartesian_reflex",)


class Errors:
    """``franky.Errors``: one flag per libfranka error; ``repr`` lists the set ones."""

    def __init__(self, flags: set[str]) -> None:
        self._flags = frozenset(flags)

    def __getattr__(self, name: str) -> bool:
        if name.startswith("_"):
            raise AttributeError(name)
        return name in self._flags

    def __repr__(self) -> str:
        return "[" + ", ".join(f'"{f}"' for f in sorted(self._flags)) + "]"


@dataclass
class Standin:
    """What a test controls: the clock, the robots created, and the faults to inject."""

    clock: VirtualClock = field(default_factory=VirtualClock)
    robots: list[Robot] = field(default_factory=list)
    connect_error: str | None = None
    hold_callbacks: bool = False  # keep reaction/motion callbacks queued until deliver_callbacks()
    max_join_s: float = 3600.0

    def deliver_callbacks(self) -> None:
        """Run the queued callbacks of every robot (franky runs them on another thread, later)."""
        for robot in self.robots:
            robot.run_callbacks(force=True)


class Robot:
    """A Franka arm behind franky's documented API, moving in robot time (see the package doc)."""

    standin: Standin  # set on the per-module subclass by make_franky()

    def __init__(self, fci_hostname: str, *_: Any, **__: Any) -> None:
        if self.standin.connect_error:
            raise NetworkException(self.standin.connect_error)
        self.fci_hostname, self._clock = fci_hostname, self.standin.clock
        # An FR3's maxima (franky's source with libfranka >= 0.10; the guide lists a Panda's 3, 9)
        self.translation_velocity_limit = DynamicsLimit(1.7, "translation velocity [m/s]")
        self.translation_acceleration_limit = DynamicsLimit(13.0, "translation acceleration [m/s²]")
        self._rdf, self._pose, self._vel = RelativeDynamicsFactor(1.0), HOME, (0.0, 0.0, 0.0)
        self._lock, self._t_us = threading.RLock(), self._clock.now_us
        self._motion: Motion | None = None
        self._profile: Profile | None = None
        self._rel0 = self._abs0 = 0.0
        self._stored: BaseException | None = None
        self._errors: set[str] = set()
        self._last_errors: set[str] = set()
        self._queued: list[tuple[Callable[..., None], tuple[Any, ...]]] = []
        self.external_force: Callable[[Vec3], Vec3] = lambda p: (0.0, 0.0, 0.0)
        self.faults: list[Fault] = []
        self.moves: list[Motion] = []  # every motion started, reactions' included
        self.standin.robots.append(self)

    # --- state -------------------------------------------------------------------------
    @property
    def relative_dynamics_factor(self) -> RelativeDynamicsFactor:
        """The global factor; motions' and waypoints' factors multiply it."""
        return self._rdf

    @relative_dynamics_factor.setter
    def relative_dynamics_factor(self, value: Any) -> None:
        self._rdf = RelativeDynamicsFactor.of(value)

    @property
    def state(self) -> SimpleNamespace:
        """``franky.RobotState`` (the fields the stand-in models)."""
        with self._lock:
            self._catch_up()
            return self._state()

    def _state(self) -> SimpleNamespace:
        force = self.external_force(self._pose.translation)
        return SimpleNamespace(
            O_F_ext_hat_K=[*force, 0.0, 0.0, 0.0],
            current_errors=Errors(self._errors),
            last_motion_errors=Errors(self._last_errors),
        )

    @property
    def current_cartesian_state(self) -> SimpleNamespace:
        """End-effector pose (``.pose.end_effector_pose``) and twist (``.velocity``)."""
        with self._lock:
            self._catch_up()
            return SimpleNamespace(
                pose=SimpleNamespace(end_effector_pose=self._pose),
                velocity=SimpleNamespace(end_effector_twist=Twist(self._vel)),
            )

    @property
    def is_in_control(self) -> bool:
        """True while a motion runs."""
        with self._lock:
            self._catch_up()
            return self._motion is not None

    @property
    def has_errors(self) -> bool:
        """True after an arm error until recover_from_errors()."""
        with self._lock:
            self._catch_up()
            return bool(self._errors)

    def recover_from_errors(self) -> bool:
        """Clear the arm's error state (a stored motion exception stays until joined)."""
        with self._lock:
            self._errors.clear()
            return True

    # --- motions -----------------------------------------------------------------------
    def move(self, motion: Motion, asynchronous: bool = False, **_: Any) -> None:
        """Start ``motion`` (it takes over a running one of the same control type); without
        ``asynchronous`` wait for it to end. A stored exception is raised here first."""
        with self._lock:
            self._catch_up()
            self._raise_stored()
            if motion.started:
                raise MotionReuseException("This motion object has already been started before.")
            if self._errors:
                raise ControlException(
                    "libfranka: Move command rejected: command not possible in "
                    f'the current mode ("Reflex")! {Errors(self._errors)}'
                )
            if self._motion is not None and self._motion.control != motion.control:
                raise InvalidMotionTypeException("The type of motion cannot change during runtime.")
            if self._motion is None:
                self._abs0 = self._now()
            self._start(motion)
        if not asynchronous:
            self.join_motion()

    def join_motion(self, timeout: float | None = None) -> bool:
        """Wait (in robot time) up to ``timeout`` s for the motion to end; True if it ended.
        Raises the exception the motion ended with, once."""
        with self._lock:
            self._catch_up()
            limit = self.standin.max_join_s if timeout is None else max(timeout, 0.0)
            deadline = self._t_us + round(limit * 1e6)
            while self._motion is not None and self._t_us < deadline:
                self._clock.advance(min(TICK_US, deadline - self._t_us) / 1e6)
                self._catch_up()
            if self._motion is not None:
                if timeout is None:
                    raise RuntimeError("franky stand-in: join_motion() would block forever")
                return False
            self._raise_stored()
            return True

    def poll_motion(self) -> bool:
        """franky's ``joinMotion(0 ms)``: True once the motion has ended (its C++ docstring says
        "whether the robot is still in motion", the opposite of what the code returns)."""
        return self.join_motion(0.0)

    def stop(self) -> None:
        """libfranka's stop: a running motion is aborted with a ControlException."""
        with self._lock:
            self._catch_up()
            if self._motion is not None:
                self._abort(ControlException("libfranka: Motion aborted by Robot::stop()"), set())

    # --- the control loop ---------------------------------------------------------------
    def _now(self) -> float:
        return self._t_us / 1e6

    def _raise_stored(self) -> None:
        if self._stored is not None:
            exc, self._stored = self._stored, None
            raise exc

    def _start(self, motion: Motion) -> None:
        motion.started = True
        rdf = self._rdf * motion.relative_dynamics_factor
        limits = Limits(
            rdf.velocity * self.translation_velocity_limit.get(),
            rdf.acceleration * self.translation_acceleration_limit.get(),
            self._pose,
        )
        self._profile = motion.plan(self._now(), self._pose.translation, self._vel, limits)
        self._motion, self._rel0 = motion, self._now()
        self.moves.append(motion)

    def _abort(self, exc: BaseException, errors: set[str]) -> None:
        self._stored, self._motion, self._vel = exc, None, (0.0, 0.0, 0.0)
        self._errors |= errors
        self._last_errors = set(errors)

    def _catch_up(self) -> None:
        while self._t_us + TICK_US <= self._clock.now_us:
            self._t_us += TICK_US
            self._tick()
        self.run_callbacks()

    def _tick(self) -> None:
        motion, profile, t = self._motion, self._profile, self._now()
        if motion is None or profile is None:
            return
        for fault in self.faults:
            if fault.at_s <= t:
                self.faults.remove(fault)
                self._abort(ControlException(fault.message), set(fault.errors))
                return
        p, self._vel = profile.state(t)
        self._pose = Affine(p, self._pose.quaternion)
        state, rel, abs_ = self._state(), t - self._rel0, t - self._abs0
        # The control signal: franky.CartesianVelocities (O_dP_EE) or CartesianPose (O_T_EE)
        signal = (
            SimpleNamespace(O_T_EE=self._pose)
            if motion.control == "cartesian_pose"
            else SimpleNamespace(O_dP_EE=[*self._vel, 0.0, 0.0, 0.0])
        )
        for cb in motion.callbacks:
            self._queued.append((cb, (state, Duration(1), _ms(rel), _ms(abs_), signal)))
        if self._react(motion, state, rel, abs_):
            return
        if t >= profile.t_end:
            self._motion, self._vel, self._last_errors = None, (0.0, 0.0, 0.0), set()

    def _react(self, motion: Motion, state: SimpleNamespace, rel: float, abs_: float) -> bool:
        for reaction in motion.reactions:
            if reaction.condition((state, rel, abs_)):
                for cb in reaction.callbacks:
                    self._queued.append((cb, (state, _ms(rel), _ms(abs_))))
                if reaction.motion.started:
                    self._abort(
                        MotionReuseException("a reaction's motion was started before"), set()
                    )
                else:
                    self._start(reaction.motion)
                return True
        return False

    def run_callbacks(self, force: bool = False) -> None:
        """Run the queued callbacks (unless the stand-in holds them back)."""
        if self.standin.hold_callbacks and not force:
            return
        with self._lock:
            queued, self._queued = self._queued, []
        for cb, args in queued:
            cb(*args)


def _ms(seconds: float) -> Duration:
    return Duration(max(0, round(seconds * 1000)))
