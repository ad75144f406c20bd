"""Protocol texts the tests build again and again: one builder instead of a copy per file.

:func:`grasp_protocol` writes the usual grasp (a ramp onto the object, then ``wait_for_contact``)
with whatever the test adds around it; :func:`f1_grasp_sweep` is its most common use, F1 on the
pinch cylinder with mu swept. The text is YAML flow style, one step per line, so a test that
checks ``file:line:column`` locations can count lines.
"""

from __future__ import annotations

from collections.abc import Sequence

PINCH = "{radius_mm: 20, x_mm: 0, y_mm: 150}"
"""The pinch cylinder F1 reaches at (0, 150) mm."""
PINCH_ON_LOADCELL = "{radius_mm: 20, x_mm: 0, y_mm: 150, mount: loadcell}"
"""The pinch cylinder mounted on the load cell."""
ON_ARM = "{radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: arm}"
"""A cylinder both fingers reach, carried by the arm (pull-out tests)."""

GRIP_MEAN = "grip_N: {signal: F_N, reduce: mean, from: {step: hold}}"
"""The mean grasp force over the hold: the usual measure of :func:`f1_grasp_sweep`."""


def grasp_protocol(
    name: str,
    *,
    finger: str = "F1",
    slope_deg_s: float = 20,
    timeout_s: float = 20,
    then_mu: float | str = 2,
    obj: str = PINCH_ON_LOADCELL,
    head: Sequence[str] = (),
    before_steps: Sequence[str] = (),
    then: Sequence[str] = (),
    measures: Sequence[str] = (),
) -> str:
    """A protocol that ramps ``finger`` onto ``obj`` and waits for contact, then ``then``.

    ``head``: top-level lines between ``name`` and ``object`` (parameters, sweep); ``before_steps``:
    top-level lines between ``object`` and ``steps`` (controller, limits); ``then``: further
    steps as YAML flow mappings; ``measures``: lines ``NAME: {...}``. A string ``then_mu`` is
    written as given (e.g. ``'"${mu}"'``).
    """
    mu = then_mu if isinstance(then_mu, str) else f"{then_mu:g}"
    wait = f"kind: wait_for_contact, finger: {finger}, timeout_s: {timeout_s:g}, then_mu: {mu}"
    lines = [
        f"name: {name}",
        *head,
        f"object: {obj}",
        *before_steps,
        "steps:",
        f"  - {{kind: ramp, finger: {finger}, slope_deg_s: {slope_deg_s:g}}}",
        f"  - {{{wait}}}",
        *(f"  - {step}" for step in then),
    ]
    if measures:
        lines += ["measures:", *(f"  {m}" for m in measures)]
    return "\n".join(lines) + "\n"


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
    head = [f"parameters: {{mu: {mu[0]:g}}}", "sweep:", f"  grid: {{mu: [{values}]}}"]
    if repeats > 1:
        head.append(f"  repeats: {repeats}")
    return grasp_protocol(
        name,
        then_mu='"${mu}"',
        obj=PINCH,
        head=head,
        then=[f"{{kind: wait, id: hold, duration_s: {hold_s:g}}}"],
        measures=measures,
    )
