"""Every registered step kind has its unit tests on the scripted context."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from softgrip_lab.steps.step_registry import step_kinds

HERE = Path(__file__).parent
UNIT_TESTS = (
    "test_fingers.py",
    "test_timing.py",
    "test_excitation.py",
    "test_move_to.py",
    "test_wait_until.py",
)


def _tested_kinds() -> set[str]:
    """Kinds with a ``def test_<kind>_...`` in the unit-test modules."""
    names = set()
    for module in UNIT_TESTS:
        names |= set(re.findall(r"^def test_(\w+)", (HERE / module).read_text(), re.M))
    return {k for k in step_kinds() if any(n.startswith(f"{k}_") for n in names)}


@pytest.mark.parametrize("kind", sorted(step_kinds()))
def test_the_kind_has_a_unit_test(kind: str) -> None:
    assert kind in _tested_kinds(), f"step kind {kind!r} has no test_{kind}_... in {UNIT_TESTS}"
