"""Protocol texts the tests build again and again: one builder instead of a copy per file."""

from __future__ import annotations

from collections.abc import Sequence

GRIP_MEAN = "grip_N: {signal: F_N, reduce: mean, from: {step: hold}}"
"""The mean grasp force over the hold: the usual measure of :func:`f1_grasp_sweep`."""


def f1_grasp_sweep(
    name: str,
    mu: Sequence[float] = (0, 2, 4),
    repeats: int = 1,
    hold_s: float = 2.0,
    measures: Sequence[str] = (GRIP_MEAN,),
) -> str:
    """F1 ramps onto the pinch cylinder at (0, 150) mm, holds with ``mu`` swept, for ``hold_s``.

    The step lines are always the same text (``timeout_s: 20``, ``id: hold``), so that a test may
    still ``replace`` one of them; ``measures`` are YAML lines ``NAME: {...}``.
    """
    values = ", ".join(f"{m:g}" for m in mu)
    lines = [
        f"name: {name}",
        f"parameters: {{mu: {mu[0]:g}}}",
        "sweep:",
        f"  grid: {{mu: [{values}]}}",
    ]
    if repeats > 1:
        lines.append(f"  repeats: {repeats}")
    lines += [
        "object: {radius_mm: 20, x_mm: 0, y_mm: 150}",
        "steps:",
        "  - {kind: ramp, finger: F1, slope_deg_s: 20}",
        '  - {kind: wait_for_contact, finger: F1, timeout_s: 20, then_mu: "${mu}"}',
        f"  - {{kind: wait, id: hold, duration_s: {hold_s:g}}}",
    ]
    if measures:
        lines += ["measures:", *(f"  {m}" for m in measures)]
    return "\n".join(lines) + "\n"
