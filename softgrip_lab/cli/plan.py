"""``sglab plan``: rehearse a protocol on the rig's twin and print its timelines."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import click

from softgrip_lab.cli.common import FILE, SEED
from softgrip_lab.core.errors import TrialFailed

if TYPE_CHECKING:
    from rich.console import Console
    from rich.table import Table

    from softgrip_lab.run.rehearsal import Plan, PointPlan


@click.command("plan")
@click.argument("protocol", type=FILE)
@click.option(
    "--rig",
    type=FILE,
    default=None,
    help="Rig file whose timing, gains and thresholds the rehearsal uses.",
)
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the rehearsal.")
@click.option("--set", "sets", multiple=True, metavar="NAME=VALUE", help="Override a parameter.")
@click.option(
    "--draws",
    type=click.IntRange(1, 1000),
    default=1,
    show_default=True,
    help="vary: draws rehearsed per sweep point, spread over the samples.",
)
def command(protocol: Path, rig: Path | None, seed: int, sets: tuple[str, ...], draws: int) -> None:
    """Rehearse PROTOCOL on the rig's twin: timelines, durations, predicted failures.

    Applies the checks of `sglab run` first (exit 2). Touches no hardware. Exit 1 when the twin
    predicts a trial fails.
    """
    from rich.console import Console

    from softgrip_lab.preflight.limit_gate import load_checked
    from softgrip_lab.protocol.loader import parse_overrides
    from softgrip_lab.rig.rigfile import load_rig
    from softgrip_lab.run.rehearsal import plan_protocol

    rig_file, rig_path = load_rig(rig, protocol)
    loaded = load_checked(protocol, rig_file, rig_path, parse_overrides(sets))  # one pass
    result = plan_protocol(loaded, rig_file, seed, rig_path, draws)
    console = Console()
    if not console.is_terminal:
        console = Console(width=120)
    print_plan(result, console)
    sys.exit(TrialFailed.exit_code if result.failures else 0)


def _point_title(p: PointPlan, plan: Plan) -> str:
    values = ", ".join(f"{k} = {v}" for k, v in p.values.items()) or "no sweep"
    draw = f", draw {p.sample} of {plan.samples}" if plan.samples > 1 else ""
    state = "[green]completes[/green]" if p.status == "completed" else f"[red]{p.status}[/red]"
    return f"point {p.point} ({values}{draw}), trial {p.trial}: {state} in {p.duration_s:.1f} s"


def point_table(p: PointPlan, plan: Plan) -> Table:
    """The timeline of one rehearsed trial, every contact marked in the step it happened in."""
    from rich.table import Table

    table = Table(title=_point_title(p, plan), title_justify="left")
    for col, justify in (
        ("#", "right"),
        ("step", "left"),
        ("start s", "right"),
        ("end s", "right"),
        ("takes s", "right"),
        ("", "left"),
    ):
        table.add_column(col, justify=justify)  # type: ignore[arg-type]
    for s in p.steps:
        end = "" if s.end_s is None else f"{s.end_s:.1f}"
        took = "" if s.end_s is None else f"{s.end_s - s.start_s:.1f}"
        notes = [
            f"{f} contact at {t:.1f} s"
            for f, t in p.contacts
            if s.start_s < t <= (s.end_s if s.end_s is not None else math.inf)
        ]
        table.add_row(str(s.index), s.label, f"{s.start_s:.1f}", end, took, "; ".join(notes))
    return table


def _drawn(p: PointPlan) -> str:
    return ", ".join(f"{k} = {v:.4g}" for k, v in p.varied.items())


def _rehearsed(plan: Plan) -> str:
    """Which of the sweep's trials the rehearsal ran, and how the rest are timed."""
    if plan.samples == 1:
        return (
            f"rehearsed the first repeat of each of the {plan.n_points} point(s); "
            "the other repeats are timed like it"
        )
    draws = plan.draws
    shown = ", ".join(str(s) for s in draws)
    return (
        f"rehearsed vary: draw(s) {shown} of {plan.samples} at each of the {plan.n_points} "
        f"point(s) ({len(plan.points)} trials); the other draws and repeats are timed as the "
        "mean of their point's rehearsals"
    )


def _print_detection(p: PointPlan, console: Console) -> None:
    """The detection scoring of a rehearsed trial, and a warning per false or missed contact."""
    if not p.detection:
        return
    shown = ", ".join(
        f"{k} = {'-' if math.isnan(v) else f'{v:.4g}'}" for k, v in p.detection_columns.items()
    )
    console.print(f"  contact detection against the twin's truth: {shown}")
    for warning in p.detection_warnings:
        console.print(f"  [yellow]warning:[/yellow] {warning}")


def print_plan(plan: Plan, console: Console) -> None:
    """Timelines per rehearsed trial, predicted measures, the sweep's duration and failures."""
    from softgrip_lab.run.rehearsal import hms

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
        _print_detection(p, console)
    samples = f" x {plan.samples} draws" if plan.samples > 1 else ""
    console.print(
        f"\n{plan.protocol} on rig {plan.rig}: {plan.n_trials} trial(s) "
        f"({plan.n_points} points{samples} x {plan.repeats} repeats), "
        f"expected machine time {hms(plan.total_s)}"
    )
    console.print(_rehearsed(plan))
    if plan.prompts_per_trial:
        console.print(
            f"plus {plan.prompts_per_trial} operator prompt(s) per trial "
            f"({plan.prompts_per_trial * plan.n_trials} in all), not counted"
        )
    if plan.detection_problems:
        console.print(
            f"[yellow]warning: the contact detector was false or missed a contact in "
            f"{len(plan.detection_problems)} of {len(plan.points)} rehearsed trials: "
            "the trials complete, but on the real rig the grasp would start in free air "
            "or crush the object[/yellow]"
        )
    if plan.failures:
        console.print(
            f"[red]the twin predicts {len(plan.failures)} of {len(plan.points)} "
            f"rehearsed trials fail[/red]"
        )
    else:
        console.print("the twin predicts every rehearsed trial completes")
