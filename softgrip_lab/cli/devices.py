"""``sglab devices check``: open each device of a rig, read it once, vent, print a table."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from softgrip_lab.cli.common import FILE, rig_file
from softgrip_lab.core.errors import DeviceError


@click.group("devices")
def command() -> None:
    """Device drivers of a rig."""


@command.command("check")
@click.option("--rig", type=FILE, required=True, help="Rig file whose devices to check.")
def check(rig: Path) -> None:
    """Open each device of RIG, read it once, vent, and print a table. Exit 1 if any fails."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from softgrip_lab.rig.devcheck import check_devices

    rig_ = rig_file(rig)
    checks = check_devices(rig_)
    table = Table(title=f"devices of rig {rig_.name}")
    for col in ("device", "driver", "status", "latency ms", "answer"):
        table.add_column(col)
    for c in checks:
        status = "[green]ok[/green]" if c.ok else "[red]FAILED[/red]"
        latency = "" if not c.ok else f"{c.latency_ms:.2f}"
        table.add_row(c.role, c.driver, status, latency, escape(c.detail))
    Console(width=160).print(table)
    sys.exit(0 if all(c.ok for c in checks) else DeviceError.exit_code)
