"""Every shipped protocol validates and runs to completion in simulation; every rig file loads.

The files are found by glob, so a protocol added to protocols/ is covered without editing this.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import softgrip_lab
from softgrip_lab.protocol.loader import load_protocol
from softgrip_lab.rig.rigfile import load_rig

PROTOCOLS = Path(__file__).resolve().parents[1] / "protocols"
RIGS = PROTOCOLS / "rigs"
PROTOCOL_FILES = sorted(p for p in PROTOCOLS.rglob("*.yaml") if RIGS not in p.parents)
RIG_FILES = sorted(RIGS.glob("*.yaml"))


def _id(path: Path) -> str:
    return path.relative_to(PROTOCOLS).as_posix()


def test_the_globs_find_the_shipped_files():
    names = {p.name for p in PROTOCOL_FILES}
    assert {"pullout_sweep.yaml", "light_touch.yaml"} <= names
    assert "sim.yaml" in {p.name for p in RIG_FILES}


@pytest.mark.parametrize("path", PROTOCOL_FILES, ids=_id)
def test_protocol_validates(path: Path):
    loaded = load_protocol(path)
    assert loaded.name
    assert loaded.n_trials >= 1
    assert loaded.model.measures, f"{path.name} names no measure"


def _quick(path: Path) -> dict[str, int]:
    """A robustness study runs 2 draws per point here (200 in the file); the rest as shipped."""
    return {"samples": 2} if "samples" in load_protocol(path).parameters else {}


@pytest.mark.parametrize("path", PROTOCOL_FILES, ids=_id)
def test_protocol_runs_to_completion_in_simulation(path: Path, tmp_path: Path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may land in the repository's reports/
    loaded = load_protocol(path, _quick(path))
    out = tmp_path / "run"
    run = softgrip_lab.run_protocol(path, out=out, overrides=_quick(path))
    assert run.dir == out
    assert run.status == "completed", run.manifest.reason
    summary = run.summary
    assert len(summary) == loaded.n_trials
    assert set(summary["status"]) == {"completed"}, summary[["trial", "status", "reason"]]
    for name in loaded.model.measures:
        assert name in summary.columns, name
        values = [float(v) for v in summary[name]]
        bad = [i for i, v in enumerate(values) if not math.isfinite(v)]
        assert not bad, f"{name} not finite in trials {bad}"
    assert (out / "manifest.json").is_file() and (out / "summary.csv").is_file()
    assert not (tmp_path / "reports").exists()


@pytest.mark.parametrize("path", RIG_FILES, ids=_id)
def test_rig_file_validates(path: Path):
    rig, where = load_rig(path)
    assert Path(where) == path
    assert rig.name
    assert rig.Ts_s > 0
