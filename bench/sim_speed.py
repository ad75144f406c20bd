"""How many times faster than real time the pull-out sweep simulates, on one core.

Every trial writes its forces.csv at the twin's load-cell rate (1 kHz), so the figure includes
the 1.4 million rows of 1 kHz force samples. Prints simulated seconds, wall seconds and their
ratio (target: >= 1000x). Run it as
``python bench/sim_speed.py [--repeat N]``; it writes its runs into a temporary folder.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from softgrip_lab.engine.runner import run_protocol

PROTOCOL = Path(__file__).resolve().parents[1] / "protocols" / "pullout_sweep.yaml"


def simulated_seconds(run_dir: Path) -> float:
    """Sum of the trials' durations, read from their trial_end events."""
    total = 0.0
    for events in sorted(run_dir.glob("trials/*/events.jsonl")):
        last = json.loads(events.read_text().splitlines()[-1])
        total += float(last["t_s"])
    return total


def main() -> None:
    """Run the sweep ``--repeat`` times and print the best speed."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core, as the target says
    best = None
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeat):
            t0 = time.perf_counter()
            run = run_protocol(PROTOCOL, out=Path(tmp) / f"run{i}")
            wall = time.perf_counter() - t0
            sim = simulated_seconds(run.dir)
            best = wall if best is None or wall < best else best
        print(f"pull-out sweep: {run.manifest['n_trials']} trials, {sim:.0f} s simulated")
        print(f"wall time (best of {args.repeat}): {best:.3f} s on one core")
        print(f"speed: {sim / best:.0f}x real time (target >= 1000x)")


if __name__ == "__main__":
    main()
