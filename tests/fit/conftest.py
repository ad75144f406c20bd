"""The small runs the fit's tests fit the twin to (softgrip_lab.testing.fit_runs)."""

from __future__ import annotations

import pytest

from softgrip_lab.testing.fit_runs import Recorded, record_fit_runs


@pytest.fixture(scope="session")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Recorded:
    """The two small runs recorded on the perturbed twin, once per session."""
    return record_fit_runs(tmp_path_factory.mktemp("fit_runs"))
