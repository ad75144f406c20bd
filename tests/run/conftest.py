"""Fixtures of the run tests: a run directory's data, to compare two runs byte for byte."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest


def _run_files(run: Path) -> dict[str, bytes]:
    """Every trial file and summary.csv of a run directory, by path relative to it."""
    out = {
        p.relative_to(run).as_posix(): p.read_bytes()
        for p in (run / "trials").rglob("*")
        if p.is_file()
    }
    out["summary.csv"] = (run / "summary.csv").read_bytes()
    return out


@pytest.fixture(scope="session")
def run_files() -> Callable[[Path], dict[str, bytes]]:
    """``run_files(run_dir)``: the bytes of a run's data, to compare two runs exactly."""
    return _run_files
