"""Tick lateness while an operator prompt waits, against the same protocol with a plain wait.

The rig: the twin's devices on the real-time clock (Ts = 10 ms); the operator answers after
``--wait`` seconds. Prints both runs' lateness figures and samples written during the wait.
Target: the same lateness as without the prompt (the old loop woke ``--wait`` s late, then ran
the missed ticks back to back).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import pandas as pd

from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.runner import Run, run_loaded

PROTOCOL = """
name: prompt_lateness
steps:
  - kind: ramp
    finger: both
    slope_deg_s: 2
    to_deg: 40
    detect_contact: false
  - kind: wait
    duration_s: 0.5
{middle}
  - kind: wait
    duration_s: 0.5
"""
PROMPT = "  - kind: prompt\n    message: Ready?"


def _run(middle: str, rig: RigFile, out: Path, wait: float) -> Run:
    text = PROTOCOL.format(middle=middle)
    return run_loaded(
        load_protocol_text(text), rig, "bench", out, operator=lambda message: time.sleep(wait)
    )


def main() -> None:
    """Run both protocols and print their lateness figures side by side."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--wait", type=float, default=10.0, help="operator's answer time (s)")
    parser.add_argument("--Ts", type=float, default=0.01)
    args = parser.parse_args()
    rig = RigFile(clock="realtime", Ts_s=args.Ts)
    with tempfile.TemporaryDirectory() as tmp:
        plain = _run(f"  - kind: wait\n    duration_s: {args.wait}", rig, Path(tmp) / "a", 0)
        asked = _run(PROMPT, rig, Path(tmp) / "b", args.wait)
        rows = pd.read_csv(asked.dir / "trials" / "000" / "samples.csv")
        during = int((rows["step"] == 2).sum())
    for name, run in (("wait  ", plain), ("prompt", asked)):
        t = run.manifest.timing
        print(
            f"{name}: {t['ticks']} ticks, lateness median {t['median_lateness_ms']:.3f} ms, "
            f"p99 {t['p99_lateness_ms']:.3f} ms, max {t['max_lateness_ms']:.1f} ms, "
            f"{t['missed_deadlines']} missed deadlines"
        )
    print(
        f"samples written while the prompt waited: {during} "
        f"(one per tick: {args.wait / args.Ts:.0f} expected)"
    )
    p99 = asked.manifest.timing["p99_lateness_ms"] / max(
        plain.manifest.timing["p99_lateness_ms"], 1e-3
    )
    print(f"p99 lateness, prompt / wait: {p99:.2f}")


if __name__ == "__main__":
    main()
