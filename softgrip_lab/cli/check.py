"""``sglab check``: validate protocols, run each on its rig's twin with its ``expect:`` checks.

One line per protocol on stdout (ok / invalid / failed / expectation failed, with its time),
why on stderr; ``--junit FILE`` writes JUnit XML for a CI server. The engine is imported when
the command runs.
"""

from __future__ import annotations

import tempfile
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING

import click

from softgrip_lab.cli.common import FILE
from softgrip_lab.core import interrupts
from softgrip_lab.core.errors import ChecksFailed

if TYPE_CHECKING:
    from softgrip_lab.run.check import CheckResult


@click.command("check")
@click.argument("paths", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--rig",
    type=FILE,
    default=None,
    help="Rig whose twin runs every protocol (default: each protocol's own: rigs/sim.yaml "
    "beside it, else the built-in twin).",
)
@click.option(
    "--junit",
    type=FILE,
    default=None,
    metavar="FILE",
    help="Also write JUnit XML (one testcase per protocol) for GitLab, GitHub or Jenkins.",
)
@click.option(
    "--workers",
    type=click.IntRange(1, 1024),
    default=1,
    show_default=True,
    help="Trials of each protocol in parallel processes.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    metavar="DIR",
    help="Keep the run directories under DIR/<protocol name>/ (default: a temporary "
    "folder, removed at the end).",
)
def command(
    paths: tuple[Path, ...], rig: Path | None, junit: Path | None, workers: int, out: Path | None
) -> None:
    """Check PATHS (protocol files, or folders searched for *.yaml): validate each, run it
    on the twin of its rig with its expect: checks (a check: {trials: all | one_per_point}
    section says how much of its sweep; default one_per_point).

    Exit 0 when every protocol is ok, 1 when any is invalid or fails (2: bad options, a path
    that does not exist).
    """
    from softgrip_lab.run.check import check_all, details, protocol_paths, summary_line
    from softgrip_lab.run.junit import write_junit

    interrupts.install()  # main() did it first; again for in-process callers (CliRunner)
    protocol_paths(paths)  # a missing path or an empty folder: exit 2 before anything runs

    def report(result: CheckResult) -> None:
        click.echo(result.line())
        for line in details(result):
            click.echo(line, err=True)

    with ExitStack() as stack:
        root = out or Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="sglab-check-")))
        results = check_all(list(paths), rig, root, workers, report)
    if junit is not None:
        write_junit(junit, results)
    line = summary_line(results)
    if not all(r.passed for r in results):
        raise ChecksFailed(f"{line} (not every protocol passed)")
    click.echo(line, err=True)
