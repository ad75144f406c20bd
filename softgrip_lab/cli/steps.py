"""``sglab steps``: the step kinds, their fields, sample columns and drivers, from the models."""

from __future__ import annotations

from types import UnionType
from typing import TYPE_CHECKING, Any, Literal, Union, get_args, get_origin

import click

if TYPE_CHECKING:
    from pydantic import BaseModel
    from pydantic.fields import FieldInfo
    from rich.table import Table


@click.command("steps")
def command() -> None:
    """List every step kind with its fields, the sample columns, and the device drivers."""
    print_steps()


def _type_name(info: FieldInfo) -> str:
    """A readable type: ``F1 | F2 | both`` for literals, ``float | None`` for optionals."""

    def name(t: Any) -> str:
        if get_origin(t) is Literal:
            return " | ".join(str(a) for a in get_args(t))
        if get_origin(t) in (Union, UnionType):
            return " | ".join(name(a) for a in get_args(t))
        return "None" if t is type(None) else getattr(t, "__name__", str(t))

    return name(info.annotation)


def _default(info: FieldInfo) -> str:
    return "required" if info.is_required() else repr(info.get_default(call_default_factory=True))


def _limits(info: FieldInfo) -> str:
    parts = []
    for meta in info.metadata:
        for attr, sym in (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<")):
            value: Any = getattr(meta, attr, None)
            if value is not None:
                parts.append(
                    f"{sym} {value:g}" if isinstance(value, (int, float)) else f"{sym} {value}"
                )
    extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
    unit = extra.get("unit", "")
    return " ".join(parts) + (f" {unit}" if unit else "")


def step_table(kind: str, cls: type[BaseModel]) -> Table:
    """A table of one step kind's fields, titled with the kind and what it does."""
    from rich.table import Table

    doc = (cls.__doc__ or "").strip().splitlines()[0]
    table = Table(title=f"[bold]{kind}[/bold]: {doc}", title_justify="left", expand=False)
    for col in ("field", "type", "default", "limits", "description"):
        table.add_column(col, overflow="fold")
    for name, info in cls.model_fields.items():
        if name != "kind":
            table.add_row(
                name, _type_name(info), _default(info), _limits(info), info.description or ""
            )
    return table


def print_steps() -> None:
    """Print the step kinds, the columns measures can use, and the registered drivers."""
    from rich.console import Console

    from softgrip_lab.core.columns import SAMPLE_COLUMNS
    from softgrip_lab.devices.driver_registry import ROLES, driver_names
    from softgrip_lab.protocol.events import EVENTS
    from softgrip_lab.protocol.models import Reduction
    from softgrip_lab.steps.step_registry import step_kinds

    console = Console()
    if not console.is_terminal:  # a pipe or file: do not squeeze the tables into 80 columns
        console = Console(width=140)
    from softgrip_lab.protocol.models import RepeatBody

    for kind, cls in sorted(step_kinds().items()):
        console.print(step_table(kind, cls))
    console.print(step_table("repeat (a block of steps)", RepeatBody))
    console.print(
        "\n[bold]Sample columns[/bold] (signals for measures): " + ", ".join(SAMPLE_COLUMNS)
    )
    console.print("[bold]Reduces[/bold] (docs/measures.md): " + ", ".join(get_args(Reduction)))
    console.print("[bold]Window events[/bold] ({event: KIND}): " + ", ".join(EVENTS))
    _print_checks(console)
    for role in ROLES:
        console.print(f"[bold]{role} drivers[/bold]: " + ", ".join(driver_names(role)))


def _print_checks(console: Any) -> None:
    """Derived measures and ``expect:`` bands, as tables of their fields."""
    from softgrip_lab.protocol.derived import DerivedMeasure
    from softgrip_lab.protocol.expectations import Expectation

    console.print(step_table("measures: {NAME: {expr: ...}}", DerivedMeasure))
    console.print(step_table("expect: {MEASURE: {...}}", Expectation))
