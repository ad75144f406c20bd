"""What several commands share: the seed type, the rig file of ``--rig``, the executor options."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import click

if TYPE_CHECKING:
    from softgrip_lab.rig.rigfile import RigFile

F = TypeVar("F", bound=Callable[..., Any])

SEED = click.IntRange(0, 2**64 - 1)
"""A run seed: what numpy's SeedSequence takes, refused by click before anything is made."""

FILE = click.Path(dir_okay=False, path_type=Path)
"""A file argument or option (a protocol, a rig, a CSV)."""


def rig_file(path: Path | None) -> RigFile:
    """The rig file at ``path`` (the built-in twin when None); its problems raise (exit 2)."""
    from softgrip_lab.rig.rigfile import load_rig

    return load_rig(path)[0]


def executor_options(workers_help: str) -> Callable[[F], F]:
    """``--workers`` (with its help text), ``--executor`` and ``--scheduler``."""

    def decorate(command: F) -> F:
        command = click.option(
            "--scheduler",
            metavar="ADDRESS",
            default=None,
            help="Dask scheduler address (default: a LocalCluster of --workers processes).",
        )(command)
        command = click.option(
            "--executor",
            type=click.Choice(["local", "dask"]),
            default="local",
            show_default=True,
            help="local processes, or a Dask distributed cluster ([dask] extra).",
        )(command)
        return click.option(
            "--workers",
            type=click.IntRange(1, 1024),
            default=1,
            show_default=True,
            help=workers_help,
        )(command)

    return decorate
