"""``sglab validate``: every problem of protocols (and a rig), located, without running anything."""

from __future__ import annotations

import sys
from collections.abc import Callable
from functools import partial
from pathlib import Path

import click

from softgrip_lab.cli.common import FILE
from softgrip_lab.core.errors import SglabError, ValidationFailed


@click.command("validate")
@click.argument("protocols", nargs=-1, required=True, type=FILE)
@click.option("--rig", type=FILE, default=None, help="Also validate this rig file.")
def command(protocols: tuple[Path, ...], rig: Path | None) -> None:
    """Check protocols (and a rig) without running anything. Exit 2 on any problem."""
    from softgrip_lab.preflight.limit_gate import checked_protocol
    from softgrip_lab.protocol.loader import load_protocol
    from softgrip_lab.rig.rigfile import load_rig

    bad_rig = rig is not None and _report_problems(str(rig), lambda: load_rig(rig))
    bad = int(bad_rig)

    def check(path: Path) -> None:
        if bad_rig:  # its problems are said once, above, not again for every protocol
            load_protocol(path)
            return
        try:
            rig_file, rig_path = load_rig(rig, path)
        except SglabError:
            load_protocol(path)  # the protocol's own problems first, then the rig's
            raise
        # one pass: schema, sweep points, design, limits and draws, every problem at once
        _, problems, warnings = checked_protocol(path, rig_file, rig_path)
        for warning in warnings:
            click.echo(f"{path}: {warning}", err=True)
        if problems:
            raise ValidationFailed(problems)

    for path in protocols:
        bad += _report_problems(str(path), partial(check, path))
    click.echo(
        f"{len(protocols) - (bad - int(bad_rig))} of {len(protocols)} protocols valid", err=True
    )
    sys.exit(ValidationFailed.exit_code if bad else 0)


def _report_problems(path: str, load: Callable[[], object]) -> int:
    """Run a loader; print its problems as PATH:LINE:COL lines. Returns 1 if it failed.

    Every file is checked, so the errors are collected here rather than ending the command.
    """
    try:
        load()
    except ValidationFailed as exc:
        for problem in exc.problems:
            click.echo(str(problem))
        return 1
    except SglabError as exc:
        click.echo(f"{path}:1:1: {exc}")
        return 1
    return 0
