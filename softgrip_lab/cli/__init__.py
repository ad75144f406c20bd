"""The ``sglab`` command line: one module per command, and :mod:`softgrip_lab.cli.main`.

Importing it stays light (click and the error classes): each command imports what it needs
when it runs, so that ``sglab validate`` never loads pandas, scipy, matplotlib or OpenCV.
"""

from softgrip_lab.cli.main import cli, main

__all__ = ["cli", "main"]
