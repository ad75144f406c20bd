"""Simulation is deterministic: same protocol, rig and seed give byte-identical samples."""

from __future__ import annotations

from pathlib import Path

from softgrip_lab.run.execute import trial_seed
from softgrip_lab.run.runner import run_protocol

PROTOCOL = Path(__file__).resolve().parents[2] / "protocols" / "light_touch.yaml"


def _bytes(run_dir: Path) -> bytes:
    return (run_dir / "trials" / "000" / "samples.csv").read_bytes()


def test_same_seed_same_bytes_other_seed_other_noise(tmp_path: Path) -> None:
    a = run_protocol(PROTOCOL, out=tmp_path / "a", seed=7)
    b = run_protocol(PROTOCOL, out=tmp_path / "b", seed=7)
    c = run_protocol(PROTOCOL, out=tmp_path / "c", seed=8)
    assert _bytes(a.dir) == _bytes(b.dir)
    assert _bytes(a.dir) != _bytes(c.dir)


def test_trial_seeds_depend_on_run_seed_and_index_only() -> None:
    seeds = [trial_seed(0, i) for i in range(100)]
    assert len(set(seeds)) == 100
    assert seeds == [trial_seed(0, i) for i in range(100)]
    assert trial_seed(1, 0) != trial_seed(0, 0)
