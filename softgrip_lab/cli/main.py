"""The ``sglab`` group and ``main()``: every command's errors end here, as one exit code each.

The exit code is the error class's own ``exit_code`` (softgrip_lab/core/errors.py), the way click's
``ClickException`` carries its own: no command body maps errors to codes. An exception that is
not an ``SglabError`` is a bug: one line naming a crash log with the traceback, exit 1.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any, NoReturn

import click

from softgrip_lab.cli import (
    check,
    design,
    devices,
    identify,
    plan,
    report,
    run,
    schema,
    steps,
    twin,
    validate,
    vision,
)
from softgrip_lab.core import interrupts
from softgrip_lab.core.errors import RunInterrupted, SglabError, ValidationFailed, VentFailed
from softgrip_lab.core.version import __version__

EXIT_CRASHED = 1
EXIT_CODES = """\b
Exit codes (every command):
  0    done: every trial completed, every check passed
  1    a trial or expect: failed (or is predicted to, or a loop is unstable), a device failed
  2    invalid input: a protocol, rig, option or file; located where a file is at fault
  3    venting the valves failed: the fingers may still be pressurised
  130  interrupted (Ctrl-C, SIGTERM, SIGHUP), after venting"""


def crash_log(exc: BaseException) -> str:
    """Write the traceback of an unexpected exception to a file; its path (or where it went)."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    path = Path(tempfile.gettempdir()) / f"sglab-crash-{stamp}-{os.getpid()}.log"
    text = "".join(traceback.format_exception(exc))
    try:
        path.write_text(f"sglab {__version__} {' '.join(sys.argv)}\n{text}", encoding="utf-8")
    except OSError:
        sys.stderr.write(text)  # nowhere to write it: the traceback itself, once
        return "printed above"
    return str(path)


def error_exit(exc: SglabError) -> NoReturn:
    """Say what went wrong in one place (located problems as they are); exit its code."""
    if isinstance(exc, ValidationFailed):
        message = str(exc)
    elif isinstance(exc, VentFailed):
        message = (
            f"sglab: DANGER: {exc}. The fingers may still be pressurised: close the air supply."
        )
    else:
        message = f"sglab: {exc}"
    click.echo(message, err=True)
    sys.exit(exc.exit_code)


def interrupted_exit(exc: RunInterrupted) -> NoReturn:
    """Vent what is still open, say so, print the run directory if there is one; exit 130."""
    rig = sys.modules.get("softgrip_lab.rig.assembly")  # no rig module: nothing to vent
    failures = rig.close_open_rigs() if rig is not None else []
    if failures:
        click.echo(f"sglab: DANGER: {exc}; then venting failed: {'; '.join(failures)}", err=True)
        sys.exit(VentFailed.exit_code)
    if exc.run_dir is None:
        click.echo(f"sglab: {exc}", err=True)
    else:
        click.echo(f"sglab: run aborted: {exc}; valves vented", err=True)
        click.echo(str(exc.run_dir))
    sys.exit(RunInterrupted.exit_code)


class GuardedGroup(click.Group):
    """A command group whose commands end with the exit code of the error they raised."""

    def invoke(self, ctx: click.Context) -> Any:
        """Run the command; turn its error into a message and the error class's exit code."""
        try:
            return super().invoke(ctx)
        except (click.ClickException, click.exceptions.Exit, click.Abort):
            raise
        except SglabError as exc:
            error_exit(exc)
        except RunInterrupted as exc:
            interrupted_exit(exc)
        except Exception as exc:  # noqa: BLE001 - the last resort, for bugs, by design
            first = (str(exc).splitlines() or [""])[0][:200]
            click.echo(
                f"sglab: internal error: {type(exc).__name__}: {first} (a bug in sglab, "
                f"not in your input; traceback: {crash_log(exc)})",
                err=True,
            )
            sys.exit(EXIT_CRASHED)


@click.group(
    cls=GuardedGroup, context_settings={"help_option_names": ["-h", "--help"]}, epilog=EXIT_CODES
)
@click.version_option(__version__, prog_name="sglab")
def cli() -> None:
    """Run declarative experiment protocols on a two-finger soft gripper (or its twin)."""


_COMMANDS = (
    run,
    plan,
    validate,
    check,
    steps,
    schema,
    report,
    identify,
    design,
    devices,
    twin,
    vision,
)
for _module in _COMMANDS:
    cli.add_command(_module.command)


def main() -> None:
    """Console-script entry point: the interrupt handler first, before any heavy import.

    An interrupt outside a command (start-up) still vents what is open and exits 130, without a
    traceback.
    """
    interrupts.install()
    try:
        interrupts.checkpoint("startup")
        cli()
    except RunInterrupted as exc:
        interrupted_exit(exc)
