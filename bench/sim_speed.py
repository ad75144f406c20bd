"""How many times faster than real time the pull-out sweep simulates, on one core.

Every trial writes its forces.csv at the twin's load-cell rate (1 kHz), so the figure includes
the 1.4 million rows of 1 kHz force samples. Prints simulated seconds, the best wall and CPU
(``time.process_time``) times of ``--repeat`` runs and the speed (target: >= 1000x). As a
baseline measured in the same minutes, the same sweep on the same twin with its load cell at
10 Hz (one sample per control tick, as before forces.csv had its own rate) runs between them:
its speed, and the ratio of the two CPU times, say how much the 1 kHz stream costs whatever
else the machine is doing. Run it as ``python bench/sim_speed.py [--repeat N]``; it writes its
runs into a temporary folder.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from softgrip_lab.run.runner import run_protocol

PROTOCOL = Path(__file__).resolve().parents[1] / "protocols" / "pullout_sweep.yaml"
SIM_RIG = PROTOCOL.parent / "rigs" / "sim.yaml"


def simulated_seconds(run_dir: Path) -> float:
    """Sum of the trials' durations, read from their trial_end events."""
    total = 0.0
    for events in sorted(run_dir.glob("trials/*/events.jsonl")):
        last = json.loads(events.read_text().splitlines()[-1])
        total += float(last["t_s"])
    return total


def baseline_rig(folder: Path) -> Path:
    """The shipped sim rig file with the load cell at 10 Hz (one sample per 0.1 s tick)."""
    text = SIM_RIG.read_text()
    line = "  loadcell: {driver: sim}"
    if line not in text:
        raise SystemExit(f"{SIM_RIG}: no line {line!r} to set the baseline's rate on")
    path = folder / "sim_10hz.yaml"
    path.write_text(text.replace(line, "  loadcell: {driver: sim, rate_hz: 10}"))
    return path


def timed(out: Path, rig: Path | None) -> tuple[float, float, float]:
    """One run of the sweep: (wall s, CPU s, simulated s)."""
    c0, t0 = time.process_time(), time.perf_counter()
    run = run_protocol(PROTOCOL, rig=rig, out=out)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return wall, cpu, simulated_seconds(run.dir)


def main() -> None:
    """Run the sweep and its baseline ``--repeat`` times, interleaved; print the best."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core, as the target says
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        base_rig = baseline_rig(folder)
        timed(folder / "warm", None)  # imports and first-run caches out of the figure
        full, base = [], []
        for i in range(args.repeat):
            full.append(timed(folder / f"run{i}", None))
            base.append(timed(folder / f"base{i}", base_rig))
    sim = full[0][2]
    wall, cpu = min(r[0] for r in full), min(r[1] for r in full)
    b_wall, b_cpu = min(r[0] for r in base), min(r[1] for r in base)
    print(f"pull-out sweep: 30 trials, {sim:.0f} s simulated, forces.csv at 1 kHz")
    print(
        f"best of {args.repeat}: wall {wall:.3f} s, CPU {cpu:.3f} s on one core "
        f"(load average {os.getloadavg()[0]:.1f})"
    )
    print(
        f"speed: {sim / wall:.0f}x real time by wall time, {sim / cpu:.0f}x by CPU time "
        f"(target >= 1000x)"
    )
    print(
        f"baseline, the load cell at 10 Hz, same run: wall {b_wall:.3f} s, CPU {b_cpu:.3f} s, "
        f"{base[0][2] / b_cpu:.0f}x by CPU time"
    )
    print(f"the 1 kHz stream costs {cpu / b_cpu:.2f}x the baseline's CPU time")


if __name__ == "__main__":
    main()
