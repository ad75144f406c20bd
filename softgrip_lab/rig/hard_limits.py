"""Per-tick checks of the rig's hard limits."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping

from softgrip_lab.core.errors import DeviceError, LimitExceeded
from softgrip_lab.protocol.models import ProtocolBase
from softgrip_lab.rig.assembly import Reading
from softgrip_lab.rig.rigfile import RigLimits


def check_limits(limits: RigLimits, t_s: float, m: Reading) -> None:
    """Raise :class:`LimitExceeded` naming the limit, the value and the unit."""
    if t_s > limits.max_trial_s:
        raise LimitExceeded(
            f"limits.max_trial_s: the trial ran {t_s:g} s, above the limit of "
            f"{limits.max_trial_s:g} s"
        )
    for finger, y in m.bending.items():
        if not math.isnan(y) and y > limits.max_bending_deg:
            raise LimitExceeded(
                f"limits.max_bending_deg: {finger} bending {y:.1f} deg at t = {t_s:.2f} s "
                f"exceeds the limit of {limits.max_bending_deg:g} deg"
            )
    force = math.hypot(m.wrench.fx, m.wrench.fy, m.wrench.fz)
    if force > limits.max_force_N:
        raise LimitExceeded(
            f"limits.max_force_N: force {force:.3f} N at t = {t_s:.2f} s "
            f"exceeds the limit of {limits.max_force_N:g} N"
        )


def effective_limits(rig: RigLimits, protocol: ProtocolBase) -> RigLimits:
    """The rig's limits, each tightened to the protocol's where it gives a smaller one."""
    tighter = {
        k: min(v, getattr(rig, k)) for k, v in protocol.limits.model_dump(exclude_none=True).items()
    }
    return rig.model_copy(update=tighter)


SPEED_WINDOW_TICKS = 3
"""The arm's speed is measured over this many ticks: one late tick on a real-time rig then
shifts it by a third of its lateness, not all of it."""
SPEED_TOLERANCE = 0.10
"""A measured arm speed up to 10 % above the limit is sampling jitter, not a runaway arm."""


class LimitChecker:
    """Checks one trial's ticks against its limits (the rig's, tightened by the protocol's)."""

    def __init__(self, limits: RigLimits) -> None:
        self.limits = limits
        self._arm0: tuple[float, float, float] | None = None
        self._arm: deque[tuple[float, tuple[float, float, float]]] = deque(
            maxlen=SPEED_WINDOW_TICKS + 1
        )

    def check_duties(self, t_s: float, duties: Mapping[str, float]) -> None:
        """Before the duties are written: none may exceed ``max_duty_pct``."""
        for finger, duty in duties.items():
            if duty > self.limits.max_duty_pct:
                raise LimitExceeded(
                    f"limits.max_duty_pct: {finger} duty {duty:.1f} % at t = {t_s:.2f} s "
                    f"exceeds the limit of {self.limits.max_duty_pct:g} %"
                )

    def check(self, t_s: float, m: Reading) -> None:
        """Raise :class:`LimitExceeded` naming the limit, the value and the unit."""
        check_limits(self.limits, t_s, m)
        if self._arm0 is None and not any(math.isnan(v) for v in m.arm_mm):
            self._arm0 = m.arm_mm  # an arm with no position yet must not disable the check
        travel = math.dist(m.arm_mm, self._arm0) if self._arm0 is not None else 0.0
        if travel > self.limits.max_arm_travel_mm:
            raise LimitExceeded(
                f"limits.max_arm_travel_mm: the arm travelled {travel:.1f} mm at t = {t_s:.2f} s, "
                f"beyond the limit of {self.limits.max_arm_travel_mm:g} mm"
            )
        self._check_speed(t_s, m.arm_mm)

    def _check_speed(self, t_s: float, arm_mm: tuple[float, float, float]) -> None:
        """The arm's speed from its positions over the last ticks against ``max_arm_speed_mm_s``."""
        self._arm.append((t_s, arm_mm))
        t0, p0 = self._arm[0]
        if t_s <= t0 or any(math.isnan(v) for v in (*p0, *arm_mm)):
            return
        speed = math.dist(arm_mm, p0) / (t_s - t0)
        limit = self.limits.max_arm_speed_mm_s
        if speed > limit * (1 + SPEED_TOLERANCE):
            raise LimitExceeded(
                f"limits.max_arm_speed_mm_s: the arm moved at {speed:.1f} mm/s at t = {t_s:.2f} s "
                f"(over {t_s - t0:.2f} s), above the limit of {limit:g} mm/s"
            )


class DropoutCounter:
    """Consecutive and total missing bending measurements per finger."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.run: dict[str, int] = {}
        self.total: dict[str, int] = {}

    def update(self, t_s: float, bending: dict[str, float]) -> None:
        """Count this tick; raise :class:`DeviceError` past the limit of consecutive dropouts."""
        for finger, y in bending.items():
            if math.isnan(y):
                self.run[finger] = self.run.get(finger, 0) + 1
                self.total[finger] = self.total.get(finger, 0) + 1
                if self.run[finger] > self.limit:
                    raise DeviceError(
                        f"{finger}: no bending measurement for {self.run[finger]} consecutive "
                        f"ticks at t = {t_s:.2f} s (limits.max_dropout_ticks = {self.limit})"
                    )
            else:
                self.run[finger] = 0
