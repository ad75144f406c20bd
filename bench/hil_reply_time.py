"""Reply time of the HIL bench's emulated valve board: the real driver's duty command (D) over
the pty to the emulator thread and back, the margin under the bench's per-try timeout.

Prints the D round trip (median, p99, max) over N commands and the bench's reply timeout as a
multiple of the slowest one. The emulator shares this process's CPUs and GIL, so a busy host
slows its replies (a real board's firmware does not); run it idle and under load, e.g. with
five ``python -c "while 1: pass"`` processes. Target: the timeout at least 5x the max.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from softgrip_lab.devices.valveboard.driver import ValveBoard
from softgrip_lab.testing.hil import REPLY_TIMEOUT_MS, HilBench


def main() -> None:
    """Time N duty commands, 5 ms apart, and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=1500, help="duty commands to time")
    n = parser.parse_args().n
    bench = HilBench()
    board = ValveBoard(bench.board.url, timeout_s=5.0, retries=0)  # time it, never give up
    times = []
    try:
        for i in range(n):
            t0 = time.perf_counter()
            board.set_duty({"F1": 20.0 + i % 10, "F2": 20.0})
            times.append(time.perf_counter() - t0)
            time.sleep(0.005)
    finally:
        board.close()
        bench.close()
    ms = np.array(times) * 1e3
    print(
        f"D round trip over {n} commands: median {np.median(ms):.2f} ms, "
        f"p99 {np.percentile(ms, 99):.2f} ms, max {ms.max():.1f} ms; "
        f"{int((ms > 50).sum())} above the driver's 50 ms default"
    )
    print(f"bench reply timeout {REPLY_TIMEOUT_MS} ms = {REPLY_TIMEOUT_MS / ms.max():.1f}x the max")


if __name__ == "__main__":
    main()
