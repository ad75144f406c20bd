"""The ``trials/NNN/samples.csv`` columns: a contract shared by the engine, measures and reports."""

from __future__ import annotations

FINGER_FIELDS: tuple[str, ...] = ("ref_deg", "y_deg", "error_deg", "duty_pct", "mode", "contact")


def finger_columns(finger: str) -> list[str]:
    """The per-finger sample columns, e.g. ``F1_ref_deg``."""
    return [f"{finger}_{name}" for name in FINGER_FIELDS]


SAMPLE_COLUMNS: tuple[str, ...] = (
    "t_s",
    "step",
    *finger_columns("F1"),
    *finger_columns("F2"),
    "Fx_N",
    "Fy_N",
    "Fz_N",
    "F_N",
    "arm_y_mm",
    "obj_x_mm",
    "obj_y_mm",
    "obj_disp_mm",
)
"""Every sample column in file order. ``F_N`` is the force magnitude in the plate plane,
``obj_*`` the object position where the rig knows it (simulation), else NaN; ``obj_disp_mm``
is its distance from where the trial started."""

NUMERIC_COLUMNS: frozenset[str] = frozenset(c for c in SAMPLE_COLUMNS if not c.endswith("_mode"))
"""Columns a measure can reduce (everything but the mode names)."""

FORCE_COLUMNS: tuple[str, ...] = ("t_s", "Fx_N", "Fy_N", "Fz_N", "F_N")
"""The columns of ``trials/NNN/forces.csv``: every load-cell sample, at the load cell's own rate
(trial time, the force in the load cell's frame, ``F_N`` its magnitude in the plate plane)."""

FORCE_SIGNALS: frozenset[str] = frozenset(FORCE_COLUMNS[1:])
"""Signals a measure reduces over forces.csv (when the trial has one) instead of samples.csv."""
