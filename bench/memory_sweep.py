"""Peak resident memory of a long simulated sweep (target: 10,000 trials under 500 MB).

Trials stream to disk, so nothing should accumulate in memory. The sweep: 10 ramp slopes
(2..20 deg/s) x ``--trials / 10`` repeats; each trial ramps F1 to 10 deg and waits 1 s
(11 ticks, about 1 s simulated), with two measures, on the built-in simulated rig, reports off.
An observer samples the resident set (Linux: /proc/self/statm) and the wall time every ``--every``
trials, so growth with the number of trials shows. Prints the peak RSS (``ru_maxrss``) last.

Run ``python bench/memory_sweep.py [--trials N] [--every K] [--keep DIR]``; the run goes into a
temporary folder unless ``--keep`` names one.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

import pandas as pd

from softgrip_lab.protocol.loader import LoadedProtocol, TrialPoint, load_protocol_text
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.runner import run_loaded
from softgrip_lab.trial.loop import TrialOutcome

POINTS = 10
PROTOCOL = """
name: memory_sweep
parameters:
  slope_deg_s: 2
sweep:
  grid:
    slope_deg_s: {{start: 2, stop: 20, step: 2}}
  repeats: {repeats}
steps:
  - kind: ramp
    finger: F1
    slope_deg_s: ${{slope_deg_s}}
    to_deg: 10
    detect_contact: false
  - kind: wait
    duration_s: 1
  - kind: release
    finger: F1
measures:
  peak_F1_deg:
    signal: F1_y_deg
    reduce: max
  worst_error_deg:
    signal: F1_error_deg
    reduce: max_abs
"""
PAGE_MB = os.sysconf("SC_PAGE_SIZE") / 2**20


def rss_mb() -> float:
    """The current resident set size (MB), from /proc/self/statm."""
    return int(Path("/proc/self/statm").read_text().split()[1]) * PAGE_MB


def peak_rss_mb() -> float:
    """The peak resident set size so far (MB); ru_maxrss is in kB on Linux."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


class MemoryProbe:
    """A run observer that samples RSS and wall time every ``every`` finished trials."""

    def __init__(self, every: int) -> None:
        self.every = every
        self.samples: list[tuple[int, float, float]] = []
        self._t0 = self._last = time.perf_counter()
        self.failed = 0

    def trial_started(self, tp: TrialPoint) -> None:
        """Nothing to sample at a trial's start."""

    def step_started(self, tp: TrialPoint, label: str, t_s: float) -> None:
        """Nothing to sample at a step's start."""

    def trial_finished(self, tp: TrialPoint, outcome: TrialOutcome, done: int) -> None:
        """Every ``every`` trials: print and keep (trials done, RSS MB, wall s of the block)."""
        self.failed += outcome.status != "completed"
        if done % self.every:
            return
        now = time.perf_counter()
        sample = (done, rss_mb(), now - self._last)
        self._last = now
        self.samples.append(sample)
        print(
            f"  after {done:6d} trials: RSS {sample[1]:7.1f} MB, last {self.every} trials "
            f"took {sample[2]:6.1f} s ({now - self._t0:7.1f} s in all)",
            flush=True,
        )


def sweep(trials: int) -> LoadedProtocol:
    """The sweep protocol with ``trials`` trials (a multiple of the 10 slopes)."""
    if trials < POINTS or trials % POINTS:
        raise SystemExit(f"--trials must be a multiple of {POINTS} (the slopes), got {trials}")
    return load_protocol_text(PROTOCOL.format(repeats=trials // POINTS), "<memory_sweep>")


def run(loaded: LoadedProtocol, out: Path, probe: MemoryProbe) -> None:
    """Run the sweep into ``out`` and check it wrote every trial."""
    t0 = time.perf_counter()
    result = run_loaded(loaded, RigFile(), "<built-in sim>", out=out, observer=probe)
    wall = time.perf_counter() - t0
    rows = len(pd.read_csv(out / "summary.csv"))
    print(
        f"status {result.status}; {rows} rows in summary.csv; {probe.failed} trials failed; "
        f"{wall:.1f} s wall ({wall / loaded.n_trials * 1e3:.2f} ms per trial)"
    )
    if rows != loaded.n_trials or result.status != "completed":
        raise SystemExit("the sweep did not write every trial")


def growth(probe: MemoryProbe) -> None:
    """Print how RSS and the time per block changed from the first sample to the last."""
    if len(probe.samples) < 2:
        return
    (n0, rss0, dt0), (n1, rss1, dt1) = probe.samples[0], probe.samples[-1]
    print(
        f"RSS growth from trial {n0} to {n1}: {rss1 - rss0:+.1f} MB "
        f"({(rss1 - rss0) / (n1 - n0) * 1e3:+.2f} kB per trial); "
        f"time per {probe.every} trials: {dt0:.1f} s -> {dt1:.1f} s"
    )


def main() -> None:
    """Run the sweep and print RSS along the way and its peak."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10_000, help="trials (multiple of 10)")
    parser.add_argument("--every", type=int, default=1000, help="sample RSS every K trials")
    parser.add_argument("--keep", type=Path, help="write the run here instead of a temp folder")
    args = parser.parse_args()
    loaded = sweep(args.trials)
    probe = MemoryProbe(max(1, min(args.every, args.trials)))
    print(f"RSS before the run: {rss_mb():.1f} MB (Python, numpy, pandas, pydantic loaded)")
    if args.keep is not None:
        run(loaded, args.keep, probe)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            run(loaded, Path(tmp) / "run", probe)
    growth(probe)
    print(f"peak RSS: {peak_rss_mb():.1f} MB over {loaded.n_trials} trials (target < 500 MB)")


if __name__ == "__main__":
    main()
