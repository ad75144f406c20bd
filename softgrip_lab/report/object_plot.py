"""The free object's path in the plate plane (paper Fig. 8), drawn from
:mod:`softgrip_lab.report.object_path`'s numbers; no computing here."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from softgrip_lab.report.figures import COLORS, new_figure, wrap_text
from softgrip_lab.report.object_path import ObjectPath

OBJECT_PATH_SIZE = (8.27, 8.0)


def _draw_fingers(ax: Any, path: ObjectPath, when: str, style: str) -> None:
    """Both fingers of ``path`` at its start or end, and their tips."""
    poses = path.start if when == "start" else path.end
    for f, pose in poses.items():
        ax.plot(pose.arc_mm[:, 0], pose.arc_mm[:, 1], style, color=COLORS[f], lw=2.0, alpha=0.8)
        tip = pose.tip_mm
        label = f"{f} at the {when} ({pose.bending_deg:.1f} deg)"
        ax.plot(*tip, "o" if when == "end" else "s", color=COLORS[f], ms=6, label=label)


def _draw_object(ax: Any, path: ObjectPath, index: int, style: str, label: str) -> None:
    """The cylinder's outline at sample ``index`` of the path."""
    from matplotlib.patches import Circle

    centre = (float(path.x_mm[index]), float(path.y_mm[index]))
    ax.add_patch(Circle(centre, path.radius_mm, fill=False, ls=style, color="0.3", label=label))


def _draw_paths(ax: Any, paths: Sequence[ObjectPath], shown: ObjectPath) -> None:
    """Every trial's centre path (grey), the shown one's in black: + at its start, x at its end."""
    for p in paths:
        if p is not shown:
            ax.plot(p.x_mm, p.y_mm, "-", color="0.6", lw=0.8)
    ax.plot(shown.x_mm, shown.y_mm, "-", color="k", lw=1.6, label=f"trial {shown.trial}: centre")
    ax.plot(shown.x_mm[0], shown.y_mm[0], "k+", ms=10)
    ax.plot(shown.x_mm[-1], shown.y_mm[-1], "kx", ms=10)


def object_path_figure(paths: Sequence[ObjectPath], shown: ObjectPath, title: str) -> Any:
    """Top: the plate with the fingers and the cylinder of ``shown`` at the start (dashed) and
    at the end of the grasp (solid); bottom: every trial's centre path, magnified."""
    fig = new_figure(OBJECT_PATH_SIZE)
    scene, zoom = fig.subplots(2, 1, height_ratios=[3, 2])
    _draw_paths(scene, paths, shown)
    _draw_object(scene, shown, 0, "--", "cylinder at the start")
    _draw_object(scene, shown, -1, "-", f"cylinder at t = {shown.t_end_s:g} s")
    _draw_fingers(scene, shown, "start", "--")
    _draw_fingers(scene, shown, "end", "-")
    dx, dy = shown.displacement_mm
    head = f"{title}; trial {shown.trial}: dx = {dx:+.2f} mm, dy = {dy:+.2f} mm"
    caveat = (
        "fingers: one arc at the bending the camera saw, dashed at the start, solid at the end "
        "of the grasp (a finger pressed on the object is not one arc)"
    )
    scene.set_title("\n".join(wrap_text(head, 90) + wrap_text(caveat, 100)), fontsize=9)
    _draw_paths(zoom, paths, shown)
    zoom.set_title(f"object centre, magnified ({len(paths)} trial(s); + start, x end of the grasp)")
    for ax in (scene, zoom):
        ax.set_xlabel("X (mm, rig frame: toward F1)")
        ax.set_ylabel("Y (mm, toward the fingertips)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    scene.legend(fontsize=7, loc="lower left")
    return fig
