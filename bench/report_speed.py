"""Time to write the reports of the 30-trial pull-out sweep, against the time to run it.

Runs ``protocols/pullout_sweep.yaml`` on the default twin (seed 0, in-process, no report), then
times ``write_reports`` on that run directory, ``--repeat`` times (the best is kept: the least
disturbed by other work). The baseline is the run itself, measured in the same process, so the
ratio holds across machines. It replaces a timed assertion that once lived in the test suite
(``tests/report/test_report_sim.py``): about 2.5 s on an idle 2-core machine.
Run it as ``python bench/report_speed.py``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from softgrip_lab.protocol.loader import load_protocol
from softgrip_lab.report import write_reports
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.runner import run_loaded

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    """Print the report time, the run time and their ratio."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    loaded = load_protocol(ROOT / "protocols" / "pullout_sweep.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        t0 = time.perf_counter()
        run_loaded(loaded, RigFile(), "default twin", out, seed=0)
        run_s = time.perf_counter() - t0
        best = min(_timed(out) for _ in range(args.repeat))
    print(f"run (baseline): {run_s:.2f} s")
    print(f"write_reports:  {best:.2f} s (best of {args.repeat})")
    print(f"ratio report / run: {best / run_s:.2f}")


def _timed(run_dir: Path) -> float:
    t0 = time.perf_counter()
    write_reports(run_dir)
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
