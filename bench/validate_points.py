"""How long validating a 100,000-point sweep takes: schema at every point, and the limit gate.

Two sweeps of 100,000 points each (2 x 50,000): one whose pull speed takes every value of the
big axis (100,000 distinct resolutions of that step: the worst case), and one whose big axis
only feeds an operator message (each step resolved a few times). The baseline is validating the
same protocol without its sweep, measured in the same run; the old loader validated the whole
protocol at every point (and stopped after 2,000), so ``points x baseline`` estimates what every
point would have cost that way. Run it as ``python bench/validate_points.py [--repeat N]``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

from softgrip_lab.preflight.limit_gate import limit_problems
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile

SWEEP = """\
name: bench
parameters: {v: 10, k: 0}
sweep:
  grid:
    d: [1, 2]
    k: {start: 0, stop: 49999, step: 1}
limits: {max_arm_speed_mm_s: 90}
object: {radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: arm}
steps:
  - {kind: ramp, finger: both, slope_deg_s: 4, to_deg: 30}
  - {kind: prompt, message: "point ${k}"}
  - {kind: wait, duration_s: "${d}"}
  - {kind: pull, axis: -Y, speed_mm_s: SPEED, distance_mm: 10}
"""


def _best(fn: Callable[[], object], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _check(text: str) -> int:
    text = text.replace("parameters: {v: 10, k: 0}", "parameters: {d: 1, k: 1}")
    loaded = load_protocol_text(text, "bench.yaml")
    assert not limit_problems(loaded, RigFile(), "rig.yaml")
    return loaded.n_trials


def main() -> None:
    """Time both sweeps and the one-point baseline; print seconds and ratios."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    single = SWEEP.split("sweep:")[0] + "steps:" + SWEEP.split("steps:")[1]
    single = single.replace("${k}", "0").replace('"${d}"', "1")
    base = _best(lambda: _check(single.replace("SPEED", "20")), args.repeat * 5)
    cases = {"speed swept over every point": "'${k}'", "speed fixed, message swept": "20"}
    print(f"baseline: one point, validated and gated: {1000 * base:.2f} ms")
    for label, speed in cases.items():
        text = SWEEP.replace("SPEED", speed)
        if speed != "20":  # k / 1000 mm/s: 0 .. 50 mm/s, inside the limit
            text = (
                text.replace("stop: 49999, step: 1", "stop: 49.999, step: 0.001")
                .replace("start: 0,", "start: 0.001,")
                .replace("stop: 49.999", "stop: 50")
                .replace("distance_mm: 10", "distance_mm: 0.01")
            )  # 10 mm at 0.001 mm/s: 10,000 s
        n = _check(text)
        wall = _best(lambda t=text: _check(t), args.repeat)
        print(
            f"{label}: {n} points in {wall:.2f} s = {wall / base:.0f}x the one-point "
            f"baseline (every point validated whole: ~{n * base:.0f} s)"
        )


if __name__ == "__main__":
    main()
