"""Speed-up of a simulated sweep with worker processes (target: >= 1.8x with 2 workers on 2 cores).

Runs the pull-out sweep (30 trials) and, for a longer figure, the pull-out robustness study cut
to ``--samples`` draws per mu, once in this process and once with ``--workers`` processes, after
an untimed warm-up run (imports, checks and first calls cost both sides the same); checks
that both wrote byte-identical trial data, and prints the wall times and their ratio. Run it as
``python bench/parallel_speedup.py [--workers 2] [--samples 20]`` on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import filecmp
import os
import tempfile
import time
from pathlib import Path

from softgrip_lab.preflight.design_gate import design_problems
from softgrip_lab.protocol.loader import load_protocol
from softgrip_lab.rig.rigfile import load_rig
from softgrip_lab.run.runner import RunOptions, run_loaded

PROTOCOLS = Path(__file__).resolve().parents[1] / "protocols"


def _same_trials(a: Path, b: Path) -> bool:
    """True when every trial file of the two runs is byte-identical."""
    names = sorted(p.relative_to(a) for p in (a / "trials").rglob("*") if p.is_file())
    match, mismatch, errors = filecmp.cmpfiles(a, b, [str(n) for n in names], shallow=False)
    return not mismatch and not errors and len(match) == len(names)


def _time(path: Path, overrides: dict[str, int], workers: int, out: Path) -> float:
    loaded = load_protocol(path, overrides)
    rig, rig_path = load_rig(None, path)
    design_problems(loaded, rig, rig_path)  # imports and cached checks: the same for both runs
    t0 = time.perf_counter()
    run = run_loaded(loaded, rig, rig_path, out, options=RunOptions(workers=workers))
    wall = time.perf_counter() - t0
    assert run.status == "completed", run.manifest.reason
    return wall


def main() -> None:
    """Time each sweep with 1 and N workers; print the speed-up."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--samples", type=int, default=20)
    args = parser.parse_args()
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"{cores} cores available; {args.workers} workers")
    sweeps = [
        (PROTOCOLS / "pullout_sweep.yaml", {}),
        (PROTOCOLS / "pullout_robustness.yaml", {"samples": args.samples}),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for path, overrides in sweeps:
            # untimed: a protocol's first run in a process pays lazy imports and first calls
            _time(path, overrides, 1, Path(tmp) / f"{path.stem}-warm-up")
            one = _time(path, overrides, 1, Path(tmp) / f"{path.stem}-1")
            many = _time(path, overrides, args.workers, Path(tmp) / f"{path.stem}-n")
            same = _same_trials(Path(tmp) / f"{path.stem}-1", Path(tmp) / f"{path.stem}-n")
            n = load_protocol(path, overrides).n_trials
            print(
                f"{path.stem} ({n} trials): 1 worker {one:.2f} s, {args.workers} workers "
                f"{many:.2f} s, speed-up {one / many:.2f}x (target >= 1.8x); "
                f"trial data identical: {same}"
            )


if __name__ == "__main__":
    main()
