"""The package contracts: the emulators live in softgrip_lab.testing, never imported at runtime."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from importlinter.application.use_cases import lint_imports
from importlinter.configuration import configure

ROOT = Path(__file__).resolve().parents[1]

MOVED = {
    "softgrip_lab.devices.valveboard.board": "softgrip_lab.testing.valveboard.board",
    "softgrip_lab.devices.valveboard.emulator": "softgrip_lab.testing.valveboard.emulator",
    "softgrip_lab.devices.valveboard.links": "softgrip_lab.testing.valveboard.links",
    "softgrip_lab.devices.loadcell.emulator_udp": "softgrip_lab.testing.loadcell.emulator_udp",
    "softgrip_lab.devices.loadcell.emulators_can": "softgrip_lab.testing.loadcell.emulators_can",
    "softgrip_lab.engine.hil": "softgrip_lab.testing.hil",
}


@pytest.mark.parametrize(("old", "new"), sorted(MOVED.items()))
def test_the_emulators_and_the_hil_bench_live_in_testing(old: str, new: str) -> None:
    """Each emulator module is under softgrip_lab.testing and no longer in a runtime package."""
    assert not _exists(old)
    assert importlib.util.find_spec(new) is not None


def _exists(module: str) -> bool:
    """True if ``module`` can be imported; a parent package that is gone means it cannot."""
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        return False


def test_the_import_contracts_hold(monkeypatch: pytest.MonkeyPatch) -> None:
    """pyproject.toml's import-linter contracts (runtime never imports testing, layers) hold."""
    monkeypatch.chdir(ROOT)
    configure()  # what the lint-imports command does first: pick the TOML reader
    assert lint_imports(config_filename=str(ROOT / "pyproject.toml"), cache_dir=None, no_logo=True)
