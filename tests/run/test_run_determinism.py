"""Simulation is deterministic: same protocol, rig and seed give byte-identical run data."""

from __future__ import annotations

from pathlib import Path

from softgrip_lab.run.execute import trial_seed
from softgrip_lab.run.runner import run_protocol

PROTOCOL = Path(__file__).resolve().parents[2] / "protocols" / "light_touch.yaml"


def test_same_seed_same_bytes_other_seed_other_noise(tmp_path: Path, run_files) -> None:
    """Every trial file and summary.csv: equal for the same seed; the samples differ for another."""
    a = run_files(run_protocol(PROTOCOL, out=tmp_path / "a", seed=7).dir)
    b = run_files(run_protocol(PROTOCOL, out=tmp_path / "b", seed=7).dir)
    c = run_files(run_protocol(PROTOCOL, out=tmp_path / "c", seed=8).dir)
    assert "trials/000/samples.csv" in a and "trials/000/events.jsonl" in a
    assert a == b
    assert a["trials/000/samples.csv"] != c["trials/000/samples.csv"]


def test_trial_seeds_depend_on_run_seed_and_index_only() -> None:
    seeds = [trial_seed(0, i) for i in range(100)]
    assert len(set(seeds)) == 100
    assert seeds == [trial_seed(0, i) for i in range(100)]
    assert trial_seed(1, 0) != trial_seed(0, 0)
