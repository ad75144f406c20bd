"""The command line's last resort: an exception nobody handled becomes one line and a crash log.

It is for bugs, never the way errors are handled: a user's mistake is a ``SglabError`` that its
command turns into a located or one-line message with exit 2.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

import click

from softgrip_lab import __version__
from softgrip_lab.errors import RunInterrupted

EXIT_CRASHED = 1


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


class GuardedGroup(click.Group):
    """A command group whose commands' unhandled exceptions end in one line naming a crash log
    with the traceback, exit 1."""

    def invoke(self, ctx: click.Context) -> Any:
        """Run the command; turn an unexpected exception into a one-line error."""
        try:
            return super().invoke(ctx)
        except (click.ClickException, click.exceptions.Exit, click.Abort, RunInterrupted):
            raise
        except Exception as exc:  # noqa: BLE001 - the last resort, by design
            first = (str(exc).splitlines() or [""])[0][:200]
            click.echo(f"sglab: internal error: {type(exc).__name__}: {first} (a bug in sglab, "
                       f"not in your input; traceback: {crash_log(exc)})", err=True)
            sys.exit(EXIT_CRASHED)
