"""What several commands share: the seed type and the rig file of ``--rig``."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

if TYPE_CHECKING:
    from softgrip_lab.rig.rigfile import RigFile

SEED = click.IntRange(0, 2**64 - 1)
"""A run seed: what numpy's SeedSequence takes, refused by click before anything is made."""

FILE = click.Path(dir_okay=False, path_type=Path)
"""A file argument or option (a protocol, a rig, a CSV)."""


def rig_file(path: Path | None) -> RigFile:
    """The rig file at ``path`` (the built-in twin when None); its problems raise (exit 2)."""
    from softgrip_lab.rig.rigfile import load_rig

    return load_rig(path)[0]
