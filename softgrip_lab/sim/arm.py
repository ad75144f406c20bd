"""Straight-line arm motion at constant speed, finishing exactly at the commanded distance."""

from __future__ import annotations

import math

from softgrip_lab.core.errors import ConfigError

Vec3 = tuple[float, float, float]

_AXES: dict[str, Vec3] = {
    "+X": (1.0, 0.0, 0.0),
    "-X": (-1.0, 0.0, 0.0),
    "+Y": (0.0, 1.0, 0.0),
    "-Y": (0.0, -1.0, 0.0),
    "+Z": (0.0, 0.0, 1.0),
    "-Z": (0.0, 0.0, -1.0),
}


def axis_vector(axis: str) -> Vec3:
    """Unit vector of an axis name ("+X", "-Y", ...); raises ConfigError for anything else."""
    try:
        return _AXES[axis.strip().upper()]
    except KeyError:
        raise ConfigError(f"unknown arm axis {axis!r}; expected one of {sorted(_AXES)}") from None


class ArmMotion:
    """Position (mm, arm frame, relative to the start) of an arm on straight moves."""

    def __init__(self) -> None:
        self._origin: Vec3 = (0.0, 0.0, 0.0)
        self._direction: Vec3 = (0.0, 0.0, 0.0)
        self._speed = 0.0
        self._distance = 0.0
        self._travelled = 0.0

    def start(self, axis: str, speed_mm_s: float, distance_mm: float) -> None:
        """Begin a move from the current position; speed and distance are magnitudes."""
        direction = axis_vector(axis)
        if not (math.isfinite(speed_mm_s) and speed_mm_s > 0.0):
            raise ConfigError(f"arm speed must be a positive number of mm/s, got {speed_mm_s!r}")
        if not (math.isfinite(distance_mm) and distance_mm >= 0.0):
            raise ConfigError(f"arm distance must be >= 0 mm, got {distance_mm!r}")
        self._origin = self.position()
        self._direction, self._speed = direction, speed_mm_s
        self._distance, self._travelled = distance_mm, 0.0

    def advance(self, dt_s: float) -> None:
        """Integrate ``dt_s`` seconds of motion; the move ends exactly at its distance."""
        if self.moving():
            self._travelled = min(self._distance, self._travelled + self._speed * dt_s)

    def path(self, duration_s: float, steps: int) -> list[Vec3]:
        """Positions at the ends of ``steps`` equal sub-steps of the next ``duration_s``, without
        moving; the last one is where :meth:`advance` (``duration_s``) takes the arm."""
        o, d = self._origin, self._direction
        reach = self._speed * duration_s if self.moving() else 0.0
        out = []
        for j in range(1, steps + 1):
            s = (
                min(self._distance, self._travelled + reach * (j / steps))
                if reach
                else self._travelled
            )
            out.append((o[0] + d[0] * s, o[1] + d[1] * s, o[2] + d[2] * s))
        return out

    def moving(self) -> bool:
        """True while the current move has distance left."""
        return self._travelled < self._distance

    def stop(self) -> None:
        """End the current move where the arm is now."""
        self._distance = self._travelled

    def position(self) -> Vec3:
        """Current position (mm) relative to where the arm started."""
        o, d, s = self._origin, self._direction, self._travelled
        return (o[0] + d[0] * s, o[1] + d[1] * s, o[2] + d[2] * s)


def yaw_rotation(yaw_deg: float) -> tuple[float, float]:
    """(cos, sin) of a yaw; multiples of 90 deg give exact 0 and +-1 so axes map cleanly."""
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    return (_snap(c), _snap(s))


def _snap(value: float) -> float:
    """Round to the nearest integer when within 1e-12 (cos 180 deg is -1, sin 180 deg is 0)."""
    nearest = float(round(value))
    return nearest if abs(value - nearest) < 1e-12 else value
