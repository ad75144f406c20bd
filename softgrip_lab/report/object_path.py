"""The free object's path in the plate plane, with the fingers at its start and end (numbers only).

A protocol whose object stands free on the plate (``mount: plate``, ``fixed: false``) can be
pushed around by the fingers; on a rig that knows the object's position (the twin: the
``obj_x_mm``, ``obj_y_mm`` sample columns, rig frame) the report draws where it went
(:func:`softgrip_lab.report.object_plot.object_path_figure`). The fingers are drawn as the
twin's single arcs at the bending the camera saw (``F1_y_deg``, ``F2_y_deg``) at the first
sample and at the end of the grasp (the last sample before the first ``release`` step, else
the trial's last), with the finger geometry of the run's rig file (the built-in twin's if that
file is gone).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from softgrip_lab.core.errors import SglabError
from softgrip_lab.report.view import RunView
from softgrip_lab.rig.rigfile import load_rig
from softgrip_lab.sim.geometry import FingerGeometry, arc_points, theta_from_marker
from softgrip_lab.sim.params import SimParams

ARC_POINTS = 41
"""Points along each drawn finger arc."""
DEFAULT_RADIUS_MM = 20.0
"""The object's radius when the protocol does not give it as a number (the twin's default)."""


@dataclass(frozen=True)
class FingerPose:
    """One finger drawn at one instant: its centre line (n, 2; base first) and bending (deg)."""

    arc_mm: np.ndarray
    bending_deg: float

    @property
    def tip_mm(self) -> tuple[float, float]:
        """The fingertip (centre line end, rig frame, mm)."""
        return float(self.arc_mm[-1, 0]), float(self.arc_mm[-1, 1])


@dataclass(frozen=True)
class ObjectPath:
    """One trial's object path (rig frame, mm) and the fingers at its start and end."""

    trial: int
    x_mm: np.ndarray
    y_mm: np.ndarray
    radius_mm: float
    start: dict[str, FingerPose]
    end: dict[str, FingerPose]
    t_end_s: float

    @property
    def displacement_mm(self) -> tuple[float, float]:
        """(dx, dy) from the first sample to the end of the grasp (mm, rig frame)."""
        return float(self.x_mm[-1] - self.x_mm[0]), float(self.y_mm[-1] - self.y_mm[0])


def _radius(value: Any) -> float:
    """The object's radius (mm); the default when the protocol sweeps it (a reference)."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return DEFAULT_RADIUS_MM


def has_free_object(protocol: dict[str, Any] | None) -> bool:
    """True when the protocol's object stands free on the plate (the fingers can move it)."""
    obj = (protocol or {}).get("object")
    if not isinstance(obj, dict):
        return False
    return obj.get("mount", "loadcell") == "plate" and obj.get("fixed", True) is False


def rig_params(view: RunView) -> SimParams:
    """The twin parameters of the run's rig file; the built-in twin's when it cannot be read."""
    path = view.manifest.rig.path
    if path is None or not Path(path).is_file():
        return SimParams()
    try:
        return load_rig(path)[0].sim
    except SglabError:  # edited since the run, or never a rig file: the report still draws
        return SimParams()


def finger_pose(geometry: FingerGeometry, bending_deg: float) -> FingerPose:
    """The finger's centre line bent to the marker angle ``bending_deg`` (a single arc)."""
    theta = theta_from_marker(geometry, max(bending_deg, 0.0))
    s = np.linspace(0.0, geometry.length_mm, ARC_POINTS)
    return FingerPose(arc_points(geometry, theta, s), bending_deg)


def grasp_end_index(samples: pd.DataFrame, release_steps: list[int]) -> int:
    """Row of the end of the grasp: the last sample before the first release step, else the last."""
    steps = pd.to_numeric(samples["step"], errors="coerce").to_numpy()
    if release_steps:
        hits = np.flatnonzero(np.isin(steps, release_steps))
        if hits.size and hits[0] > 0:
            return int(hits[0]) - 1
    return len(samples) - 1


def _poses(
    samples: pd.DataFrame, row: int, geometry: dict[str, FingerGeometry]
) -> dict[str, FingerPose]:
    """Every finger with a finite bending at ``row``."""
    out = {}
    for f, g in geometry.items():
        y = float(pd.to_numeric(samples[f"{f}_y_deg"], errors="coerce").iloc[row])
        if math.isfinite(y):
            out[f] = finger_pose(g, y)
    return out


def trial_path(
    samples: pd.DataFrame,
    trial: int,
    radius_mm: float,
    geometry: dict[str, FingerGeometry],
    release_steps: list[int],
) -> ObjectPath | None:
    """One trial's path up to the end of the grasp; None without a known object position."""
    if not {"obj_x_mm", "obj_y_mm", "step"} <= set(samples.columns):
        return None
    x = pd.to_numeric(samples["obj_x_mm"], errors="coerce").to_numpy(float)
    y = pd.to_numeric(samples["obj_y_mm"], errors="coerce").to_numpy(float)
    end = grasp_end_index(samples, release_steps)
    known = np.isfinite(x[: end + 1]) & np.isfinite(y[: end + 1])
    if not known.any():
        return None
    t_end = float(pd.to_numeric(samples["t_s"], errors="coerce").iloc[end])
    return ObjectPath(
        trial,
        x[: end + 1][known],
        y[: end + 1][known],
        radius_mm,
        _poses(samples, 0, geometry),
        _poses(samples, end, geometry),
        t_end,
    )


def object_paths(view: RunView) -> list[ObjectPath]:
    """Every completed trial's object path; empty unless the protocol's object is free."""
    if not has_free_object(view.protocol):
        return []
    params = rig_params(view)
    geometry: dict[str, FingerGeometry] = {
        f: FingerGeometry.from_params(f, p) for f, p in params.fingers.items()
    }
    radius = _radius((view.protocol or {})["object"].get("radius_mm", DEFAULT_RADIUS_MM))
    release = [i for i, s in enumerate(view.protocol_steps) if s.get("kind") == "release"]
    paths = []
    for index in view.completed["trial"]:
        if int(index) not in view.trial_indexes:
            continue
        samples = view.samples(int(index))
        if samples is not None:
            path = trial_path(samples, int(index), radius, geometry, release)
            if path is not None:
                paths.append(path)
    return paths
