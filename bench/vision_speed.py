"""Milliseconds per 640x480 frame for marker detection plus bending of both fingers, on one core.

Renders ``--frames`` noisy, blurred frames once (F1 and F2 at random bendings in 0..90 deg),
then times :func:`softgrip_lab.vision.bending.measure_frame` on them ``--repeat`` times and prints
the best pass's mean, the median single frame, frames per second and the ratio to the 2 ms target
(the camera itself delivers 30 frames per second). Run it as ``python bench/vision_speed.py``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import cv2
import numpy as np

from softgrip_lab.sim.render import RenderScene, render_frame
from softgrip_lab.vision.bending import measure_frame
from softgrip_lab.vision.config import VisionSettings

TARGET_MS = 2.0


def make_frames(n: int, seed: int) -> list[np.ndarray]:
    """``n`` rendered frames at random poses whose fingertips do not cross."""
    rng = np.random.default_rng(seed)
    scene = RenderScene()
    out = []
    for _ in range(n):
        y1 = float(rng.uniform(0.0, 90.0))
        y2 = float(rng.uniform(0.0, 90.0 - y1))  # both above ~60 deg would cross the tips
        out.append(render_frame({"F1": y1, "F2": y2}, scene, rng))
    return out


def time_pass(frames: list[np.ndarray], settings: VisionSettings) -> tuple[list[float], int]:
    """Per-frame seconds of one pass over the frames, and how many fingers had no value."""
    times, missing = [], 0
    for frame in frames:
        t0 = time.perf_counter()
        m = measure_frame(frame, settings)
        times.append(time.perf_counter() - t0)
        missing += sum(y is None for y in m.bending().values())
    return times, missing


def main() -> None:
    """Render once, time ``--repeat`` passes, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--repeat", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core, as the target says
    cv2.setNumThreads(1)
    settings = VisionSettings()
    frames = make_frames(args.frames, args.seed)
    time_pass(frames[:5], settings)  # warm-up: caches, lazy imports
    passes = [time_pass(frames, settings) for _ in range(args.repeat)]
    best_ms = min(statistics.fmean(t) for t, _ in passes) * 1e3
    median_ms = statistics.median(x for t, _ in passes for x in t) * 1e3
    missing = passes[0][1]
    print(
        f"vision: detect + bending, both fingers, 640x480, {args.frames} frames x "
        f"{args.repeat} passes, one core"
    )
    print(
        f"best pass: {best_ms:.3f} ms/frame ({1e3 / best_ms:.0f} fps); "
        f"median frame: {median_ms:.3f} ms"
    )
    print(
        f"target <= {TARGET_MS:g} ms/frame: {best_ms / TARGET_MS:.2f} of the budget "
        f"({TARGET_MS / best_ms:.1f}x faster than needed); camera delivers 30 fps"
    )
    if missing:
        print(f"warning: {missing} finger measurements missing in a pass")


if __name__ == "__main__":
    main()
