"""Tick timing of the hardware-in-the-loop rig: real valve-board and load-cell drivers against
their emulators (pty serial, loopback UDP), twin physics, real-time clock at Ts = 10 ms.

Prints the lateness of the ticks (median, p99, max) and the missed deadlines over 10,000 ticks
(100 s). Target: p99 < 1 ms and no missed deadline. For comparison, Bluesky's
``count(delay=0.01)`` gives a p99 period of 33-46 ms on this kind of machine.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np

from softgrip_lab.core.clock import RealTimeClock
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.runner import run_loaded
from softgrip_lab.testing.hil import HilBench

PROTOCOL = """
name: loop_timing
steps:
  - kind: ramp
    finger: both
    slope_deg_s: 2
    to_deg: 40
    detect_contact: false
  - kind: wait
    duration_s: {duration}
"""


def _steal_s() -> float | None:
    """CPU time the hypervisor took from this VM so far (Linux /proc/stat), in seconds."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()
    except OSError:
        return None
    return int(fields[8]) / os.sysconf("SC_CLK_TCK") if len(fields) > 8 else None


def bare_loop(ticks: int, Ts: float) -> tuple[float, int]:
    """The same real-time clock with no work at all: the machine's own floor (p99 ms, missed)."""
    clock = RealTimeClock()
    clock.start()
    late = np.array([clock.sleep_until(round(k * Ts, 9)) for k in range(1, ticks + 1)])
    return float(np.percentile(late, 99) * 1e3), int((late >= Ts).sum())


def main() -> None:
    """Run the HIL rig for the requested number of ticks and print the lateness figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--ticks", type=int, default=10_000)
    parser.add_argument("--Ts", type=float, default=0.01)
    parser.add_argument(
        "--baseline",
        action="store_true",
        help="also time a bare loop on the same clock (the machine's floor)",
    )
    args = parser.parse_args()
    steal0 = _steal_s()
    bench = HilBench()
    try:
        rig = bench.rig(RigFile(), Ts_s=args.Ts)
        text = PROTOCOL.format(duration=round(args.ticks * args.Ts, 6))
        with tempfile.TemporaryDirectory() as tmp:
            run = run_loaded(load_protocol_text(text), rig, "hil", Path(tmp) / "run")
    finally:
        bench.close()
    steal = None if steal0 is None else (_steal_s() or 0.0) - steal0
    t = run.manifest.timing
    print(
        "HIL rig (valve board over pty, Net F/T over UDP, twin physics),"
        f" Ts = {args.Ts * 1e3:g} ms,"
        f" {t['ticks']} ticks, status {run.status}"
    )
    print(
        f"lateness: median {t['median_lateness_ms']:.3f} ms, p99 {t['p99_lateness_ms']:.3f} ms, "
        f"max {t['max_lateness_ms']:.3f} ms"
    )
    print(
        f"missed deadlines: {t['missed_deadlines']} (ticks a whole period late); "
        f"overruns (> 10 % of Ts late): {t['overruns']}"
    )
    print(
        f"target p99 < 1 ms: {t['p99_lateness_ms'] / 1.0:.2f} of the budget; "
        f"Bluesky count(delay=0.01) p99 period: 33-46 ms"
    )
    if steal is not None:
        print(f"CPU time stolen by the hypervisor during the run: {steal * 1e3:.0f} ms")
    if args.baseline:
        p99, missed = bare_loop(args.ticks, args.Ts)
        print(f"bare loop on the same clock (no work): p99 {p99:.3f} ms, {missed} missed deadlines")


if __name__ == "__main__":
    main()
