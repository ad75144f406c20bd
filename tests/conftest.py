"""Shared fixtures: where the repository is, how to run ``sglab``, and in-process twin runs.

``sglab`` runs in this process (``sglab``: click's CliRunner, the same ``CompletedProcess``
answer) unless a test is about what only a process shows: signals, stdin/stdout framing, the
environment a plug-in is found through. Those use ``run_sglab``, the way a user runs it: the
console script installed next to the interpreter running the tests (so a fresh venv with the
project pip-installed tests its own script), else the CLI's entry point through
``sys.executable -c`` (``python -m softgrip_lab`` does not exist: the package has no
``__main__.py``).
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import traceback
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

import pytest

from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile, load_rig_text
from softgrip_lab.run.runner import Run, run_loaded

REPO = Path(__file__).resolve().parents[1]

_ENTRY = "import sys; sys.argv[0] = 'sglab'; from softgrip_lab.cli import main; main()"


def sglab_command() -> list[str]:
    """The argv prefix that runs ``sglab`` for the interpreter running the tests."""
    # Not resolved: in a venv, sys.executable is venv/bin/python (a symlink) and the script
    # lives in venv/bin, not next to the base interpreter the symlink points to.
    script = Path(sys.executable).parent / ("sglab.exe" if os.name == "nt" else "sglab")
    if script.is_file():
        return [str(script)]
    return [sys.executable, "-c", _ENTRY]


def sglab_env(env: Mapping[str, str | None] | None = None) -> dict[str, str]:
    """os.environ with ``env`` applied (a None value removes the variable)."""
    out = dict(os.environ)
    for key, value in (env or {}).items():
        if value is None:
            out.pop(key, None)
        else:
            out[key] = value
    return out


RunSglab = Callable[..., subprocess.CompletedProcess]


def _run_sglab(
    *args: str | os.PathLike,
    cwd: str | os.PathLike,
    env: Mapping[str, str | None] | None = None,
    input: str | None = None,
    timeout: float = 120,
) -> subprocess.CompletedProcess:
    """Run ``sglab ARGS...`` in ``cwd``; stdin is closed unless ``input`` is given."""
    return subprocess.run(
        [*sglab_command(), *map(str, args)],
        check=False,
        cwd=cwd,
        env=sglab_env(env),
        text=True,
        input=input,
        stdin=subprocess.DEVNULL if input is None else None,
        capture_output=True,
        timeout=timeout,
    )


@pytest.fixture(scope="session")
def run_sglab() -> RunSglab:
    """``run_sglab(*args, cwd=..., env=None, input=None, timeout=120)`` -> CompletedProcess."""
    return _run_sglab


# ``sglab run`` in-process installs its interrupt handlers in this process
_HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _invoke_sglab(
    *args: str | os.PathLike,
    cwd: str | os.PathLike,
    env: Mapping[str, str | None] | None = None,
    input: str | None = None,
) -> subprocess.CompletedProcess:
    """Run ``sglab ARGS...`` in this process in ``cwd``; stdin is empty unless ``input`` is given.

    An exception that escaped the command is appended to stderr as its traceback, so that a test
    looking for "Traceback" sees it as it would in a subprocess's stderr.
    """
    from click.testing import CliRunner

    from softgrip_lab.cli import cli

    argv = [str(a) for a in args]
    saved = {s: signal.getsignal(s) for s in _HANDLED}
    try:
        with contextlib.chdir(cwd):
            result = CliRunner().invoke(cli, argv, input=input, env=env, prog_name="sglab")
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)
    stderr = result.stderr
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        stderr += "".join(traceback.format_exception(result.exception))
    return subprocess.CompletedProcess(["sglab", *argv], result.exit_code, result.stdout, stderr)


@pytest.fixture(scope="session")
def sglab() -> Callable[..., subprocess.CompletedProcess]:
    """``sglab(*args, cwd=..., env=None, input=None)`` in this process -> CompletedProcess."""
    return _invoke_sglab


@pytest.fixture(scope="session")
def repo() -> Path:
    """The repository root (protocols/ and examples/ are under it)."""
    return REPO


@pytest.fixture(scope="session")
def sglab_argv() -> list[str]:
    """The argv prefix that runs ``sglab`` (for tests that need a Popen of their own)."""
    return sglab_command()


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


# -- in-process runs on the twin (engine and step tests) --------------------------------

EXACT_RIG = """
name: exact
sim:
  force_noise_N: 0
  stiffness_jitter_sigma: 0
  fingers:
    F1: {bending_noise_deg: 0}
    F2: {bending_noise_deg: 0}
"""


@pytest.fixture
def exact_rig() -> RigFile:
    """The default twin with every noise source off (exact, repeatable numbers)."""
    return load_rig_text(EXACT_RIG, "exact.yaml")


@pytest.fixture
def run_text(tmp_path: Path):
    """Run protocol text on a rig into a fresh folder; returns the Run."""
    counter = iter(range(1000))

    def run(text: str, rig: RigFile | None = None, seed: int = 0, **overrides) -> Run:
        loaded = load_protocol_text(text, "test.yaml", overrides)
        out = tmp_path / f"run{next(counter)}"
        return run_loaded(loaded, rig or RigFile(), "test-rig", out, seed)

    return run


@pytest.fixture(autouse=True)
def _no_rig_left_listed():
    """A rig left on the emergency-vent list (its vent failed on purpose) is no other test's."""
    yield
    rig = sys.modules.get("softgrip_lab.rig.assembly")
    if rig is not None:
        rig.ACTIVE_RIGS.clear()


@pytest.fixture(autouse=True)
def restore_signal_handlers() -> Iterator[None]:
    """Put the SIGINT/SIGTERM/SIGHUP handlers back after every test: ``sglab run`` in-process
    installs its own, and a test after it that interrupts the main thread must reach Python's."""
    saved = {s: signal.getsignal(s) for s in _HANDLED}
    yield
    for s, handler in saved.items():
        signal.signal(s, handler)
