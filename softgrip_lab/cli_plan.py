"""``sglab plan``: print a rehearsal of a protocol on the rig's twin."""

from __future__ import annotations

import math

from rich.console import Console
from rich.table import Table

from softgrip_lab.engine.plan import Plan, PointPlan, hms


def _point_title(p: PointPlan, plan: Plan) -> str:
    values = ", ".join(f"{k} = {v}" for k, v in p.values.items()) or "no sweep"
    draw = f", draw {p.sample} of {plan.samples}" if plan.samples > 1 else ""
    state = "[green]completes[/green]" if p.status == "completed" else f"[red]{p.status}[/red]"
    return f"point {p.point} ({values}{draw}), trial {p.trial}: {state} in {p.duration_s:.1f} s"


def point_table(p: PointPlan, plan: Plan) -> Table:
    """The timeline of one rehearsed trial, every contact marked in the step it happened in."""
    table = Table(title=_point_title(p, plan), title_justify="left")
    for col, justify in (("#", "right"), ("step", "left"), ("start s", "right"),
                         ("end s", "right"), ("takes s", "right"), ("", "left")):
        table.add_column(col, justify=justify)  # type: ignore[arg-type]
    for s in p.steps:
        end = "" if s.end_s is None else f"{s.end_s:.1f}"
        took = "" if s.end_s is None else f"{s.end_s - s.start_s:.1f}"
        notes = [f"{f} contact at {t:.1f} s" for f, t in p.contacts
                 if s.start_s < t <= (s.end_s if s.end_s is not None else math.inf)]
        table.add_row(str(s.index), s.label, f"{s.start_s:.1f}", end, took, "; ".join(notes))
    return table


def _drawn(p: PointPlan) -> str:
    return ", ".join(f"{k} = {v:.4g}" for k, v in p.varied.items())


def _rehearsed(plan: Plan) -> str:
    """Which of the sweep's trials the rehearsal ran, and how the rest are timed."""
    if plan.samples == 1:
        return (f"rehearsed the first repeat of each of the {plan.n_points} point(s); "
                "the other repeats are timed like it")
    draws = plan.draws
    shown = ", ".join(str(s) for s in draws)
    return (f"rehearsed vary: draw(s) {shown} of {plan.samples} at each of the {plan.n_points} "
            f"point(s) ({len(plan.points)} trials); the other draws and repeats are timed as the "
            "mean of their point's rehearsals")


def print_plan(plan: Plan, console: Console) -> None:
    """Timelines per rehearsed trial, predicted measures, the sweep's duration and failures."""
    for warning in plan.warnings:
        console.print(f"[yellow]{warning}[/yellow]")
    for p in plan.points:
        console.print(point_table(p, plan))
        if p.varied:
            console.print(f"  drawn: {_drawn(p)}")
        if p.reason:
            console.print(f"  [red]predicted failure:[/red] {p.reason}")
        if p.measures:
            shown = ", ".join(f"{k} = {v:.4g}" for k, v in p.measures.items())
            console.print(f"  twin's measures: {shown}")
    samples = f" x {plan.samples} draws" if plan.samples > 1 else ""
    console.print(
        f"\n{plan.protocol} on rig {plan.rig}: {plan.n_trials} trial(s) "
        f"({plan.n_points} points{samples} x {plan.repeats} repeats), "
        f"expected machine time {hms(plan.total_s)}"
    )
    console.print(_rehearsed(plan))
    if plan.prompts_per_trial:
        console.print(f"plus {plan.prompts_per_trial} operator prompt(s) per trial "
                      f"({plan.prompts_per_trial * plan.n_trials} in all), not counted")
    if plan.failures:
        console.print(f"[red]the twin predicts {len(plan.failures)} of {len(plan.points)} "
                      f"rehearsed trials fail[/red]")
    else:
        console.print("the twin predicts every rehearsed trial completes")
