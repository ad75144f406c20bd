"""Units declared by a name's suffix: ``peak_pullout_N`` is in N, ``speed_mm_s`` in mm/s.

Columns, parameters and measures all follow it; reports label their axes with it, and
validation checks that a measure's name does not declare another unit than its reduce gives.
A time integral of a signal is named with the signal's suffix and a plain ``s``: ``impulse_Ns``
(N·s), ``iae_degs`` (deg·s); ``_deg_s`` and ``_mm_s`` are already rates.
"""

from __future__ import annotations

BASE_UNITS: tuple[tuple[str, str], ...] = (
    ("_N", "N"),
    ("_deg", "deg"),
    ("_mm", "mm"),
    ("_pct", "%"),
    ("_s", "s"),
)
"""The units a signal may be in, by suffix."""

UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_deg_s", "deg/s"),
    ("_mm_s", "mm/s"),
    ("_N_per_deg", "N/deg"),
    *((f"{suffix}s", f"{unit}·s") for suffix, unit in BASE_UNITS),  # integrals over time
    ("_pct", "%"),
    ("_deg", "deg"),
    ("_mm", "mm"),
    ("_N", "N"),
    ("_s", "s"),
    ("_kg", "kg"),
    ("_Hz", "Hz"),
)
"""Every suffix with its unit, the longer ones first (``_deg_s`` before ``_s``)."""


def unit_of_name(name: str) -> str | None:
    """The unit ``name``'s suffix declares, None for none (``mu``, ``F1_contact``)."""
    for suffix, unit in UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return None


def split_unit(name: str) -> tuple[str, str]:
    """``name`` as (stem, unit suffix): ``t_peak_N`` -> (``t_peak``, ``_N``); suffix ``""``."""
    for suffix, _ in UNIT_SUFFIXES:
        if name.endswith(suffix):
            return name[: -len(suffix)], suffix
    return name, ""


def suffix_of_unit(unit: str) -> str | None:
    """The name suffix that declares ``unit`` (``N·s`` -> ``_Ns``), None for none."""
    return next((suffix for suffix, u in UNIT_SUFFIXES if u == unit), None)
