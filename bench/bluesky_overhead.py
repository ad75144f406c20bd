"""Engine overhead per tick: our tick loop against Bluesky's RunEngine driving ophyd soft devices.

The closed-loop step: F1 ramps at 4 deg/s (to 60 deg, contact detection armed) until it touches
the fixed cylinder (r = 20 mm) at (0, 150) mm on the load cell; F2 idles; default rig file
(Ts = 0.1 s), simulated clock, trial seeds 0..N-1. At 10 deg/s the tracking lag alone crosses
e_tr and the detector fires in free air after 2 s, so the paper's 4 deg/s is used: a real
contact after about 80 ticks. Both sides run the same twin (``softgrip_lab.sim`` world) and the
same controllers (``FingerController``), and must find contact at the same tick with the same
bending in every trial (checked; exit 1 otherwise).

Per tick, ours (``build_rig`` + ``run_trial``, i.e. ``TickLoop``): read every sensor (bending of
both fingers, wrench, arm, object), update both controllers, write both duties, log events,
append the 24-column row to ``samples.csv`` (streamed into a temporary folder), check the rig
limits and dropouts, advance the step generator, advance the simulated clock.

Per tick, Bluesky (``RunEngine``, one run per trial, ``bench/bluesky/ophyd_twin.py``): trigger
the sensor device (it acquires the world's sample into 8 soft signals) and wait, ``create`` an
event, ``read`` the sensors, update both controllers in the plan, ``mv`` both valve duties (set +
wait), put the controllers' outputs into 8 soft signals and ``read`` them and the valves,
``save`` the event (18 values), advance the simulated clock. The headline uses no document
subscriber (documents are made, then dropped); a second figure adds a subscriber that writes
each run's events to a CSV file, as ours writes samples.csv.

Timed per side: every trial whole (rig or world built, run, closed), after one warm-up trial;
the RunEngine and the ophyd devices are made once, as in a session. Figure: wall time / ticks,
median over ``--repeat`` repeats. Run ``bench/bluesky/setup.sh`` once, then
``bench/bluesky/.venv/bin/python bench/bluesky_overhead.py [--trials N] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import io
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any, TextIO

from softgrip_lab.control.finger import FingerController
from softgrip_lab.core.clock import SimClock
from softgrip_lab.core.columns import SAMPLE_COLUMNS
from softgrip_lab.core.names import FINGERS
from softgrip_lab.data.writer import TrialWriter
from softgrip_lab.protocol.loader import TrialPoint, load_protocol_text
from softgrip_lab.protocol.models import ProtocolBase
from softgrip_lab.rig.assembly import build_rig, scene_of
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.sim.world import build_sim_world
from softgrip_lab.trial.loop import run_trial
from softgrip_lab.trial.spec import derive_spec

SLOPE_DEG_S, TO_DEG, TIMEOUT_S = 4.0, 60.0, 60.0
PROTOCOL = f"""
name: bluesky_overhead
object: {{radius_mm: 20, x_mm: 0, y_mm: 150, mount: loadcell}}
steps:
  - {{kind: ramp, finger: F1, slope_deg_s: {SLOPE_DEG_S}, to_deg: {TO_DEG}, detect_contact: true}}
  - {{kind: wait_for_contact, finger: F1, timeout_s: {TIMEOUT_S}}}
  - {{kind: release, finger: F1}}
"""
RIG = RigFile()
POINT = TrialPoint(0, 0, 0, {})  # one unswept trial
BENCH_ENV = Path(__file__).resolve().parent / "bluesky"
Trials = Callable[[list[int], Path | None], list[tuple[int, float]]]


class NullWriter:
    """A trial writer that writes nothing; keeps the contact bending for the cross-check."""

    def __init__(self) -> None:
        self.y_con = float("nan")

    def append(self, row: list[Any]) -> None:
        """Drop the sample."""

    def event(self, kind: str, t_s: float, /, **data: Any) -> None:
        """Drop the event; remember where F1 touched."""
        if kind == "contact":
            self.y_con = float(data["y_con_deg"])


def ours_trials(protocol: ProtocolBase) -> Trials:
    """Our trials: (ticks, F1 contact bending) per seed; samples written under ``out`` if given."""

    def run(seeds: list[int], out: Path | None) -> list[tuple[int, float]]:
        result = []
        for seed in seeds:
            rig = build_rig(RIG, protocol.object, seed)
            writer: Any = TrialWriter(out / f"{seed:03d}", SAMPLE_COLUMNS) if out else NullWriter()
            outcome = run_trial(rig, derive_spec(RIG, protocol, POINT, seed), writer)
            if out:
                writer.close()
            if outcome.status != "completed":
                raise SystemExit(f"our trial {seed} {outcome.status}: {outcome.reason}")
            result.append((round(outcome.duration_s / RIG.Ts_s) + 1, getattr(writer, "y_con", 0.0)))
        return result

    return run


class CsvSubscriber:
    """A document subscriber writing each run's events to ``<dir>/<n>.csv``, one line per event."""

    def __init__(self, folder: Path) -> None:
        self.folder, self.runs = folder, 0
        self.file: TextIO = io.StringIO()  # replaced by each run's file at its start document

    def __call__(self, name: str, doc: dict[str, Any]) -> None:
        """Open a file per run, a header per descriptor, a line per event."""
        if name == "start":
            self.file = open(self.folder / f"{self.runs:03d}.csv", "w")  # noqa: SIM115
            self.runs += 1
        elif name == "descriptor":
            self.file.write("time," + ",".join(doc["data_keys"]) + "\n")
        elif name == "event":
            self.file.write(",".join(map(str, (doc["time"], *doc["data"].values()))) + "\n")
        elif name == "stop":
            self.file.close()


def bluesky_trials(twin: ModuleType, protocol: ProtocolBase) -> Trials:
    """Bluesky's trials on the same world and controllers; a CSV subscriber if ``out`` is given."""
    from bluesky import RunEngine

    dev = twin.OphydTwin.make()
    ramp = twin.RampSpec(SLOPE_DEG_S, TO_DEG, TIMEOUT_S)
    gains = RIG.controller
    RE = RunEngine({}, call_returns_result=True)

    def run(seeds: list[int], out: Path | None) -> list[tuple[int, float]]:
        token = RE.subscribe(CsvSubscriber(out)) if out else None
        result = []
        for seed in seeds:
            clock = SimClock()
            world = build_sim_world(RIG.sim, scene_of(protocol.object), RIG.Ts_s, seed, clock)
            dev.bind(world)
            ctrl = {f: FingerController(gains, RIG.fingers[f]) for f in FINGERS}
            ticks = RE(twin.trial_plan(dev, ctrl, clock, RIG.Ts_s, ramp)).plan_result
            world.set_duty(dict.fromkeys(FINGERS, 0.0))  # vent, as our rig's close does
            result.append((ticks, ctrl["F1"].y_con))
        if token is not None:
            RE.unsubscribe(token)
        return result

    return run


def us_per_tick(trials: Trials, seeds: list[int], write: bool, repeat: int) -> tuple[float, Any]:
    """Median over repeats of wall time / ticks (after a warm-up trial); and the trials' results."""
    trials([len(seeds) + 1000], None)  # warm-up: first-call costs are not per tick
    figures, result = [], []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            result = trials(seeds, Path(tmp) if write else None)
            wall = time.perf_counter() - t0
        figures.append(wall / sum(t for t, _ in result) * 1e6)
    return statistics.median(figures), result


def load_twin() -> ModuleType | None:
    """bench/bluesky/ophyd_twin.py, or None when bluesky or ophyd is not importable."""
    sys.path.insert(0, str(BENCH_ENV))
    try:
        import ophyd_twin
    except ImportError:
        return None
    return ophyd_twin


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (Linux), else what platform says."""
    info = Path("/proc/cpuinfo")
    lines = info.read_text().splitlines() if info.is_file() else []
    names = [ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("model name")]
    return names[0] if names else platform.processor()


def line(label: str, us: float, result: list[tuple[int, float]]) -> None:
    """Print one figure."""
    print(f"{label}: {us:.1f} us/tick ({sum(t for t, _ in result)} ticks)")


def main() -> None:
    """Measure ours, then Bluesky's, and print both figures and their ratio."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20, help="trials per repeat (seeds 0..N-1)")
    parser.add_argument("--repeat", type=int, default=3, help="repeats; the median is printed")
    args = parser.parse_args()
    seeds = list(range(args.trials))
    protocol = load_protocol_text(PROTOCOL).resolve({})
    print(
        f"machine: {len(os.sched_getaffinity(0))} CPUs, {cpu_model()}, "
        f"Python {platform.python_version()}"
    )
    print(
        f"step: F1 ramp {SLOPE_DEG_S:g} deg/s until contact, {args.trials} trials, "
        f"median of {args.repeat} repeats"
    )
    x, ours_res = us_per_tick(ours_trials(protocol), seeds, True, args.repeat)
    x0, ours_ref = us_per_tick(ours_trials(protocol), seeds, False, args.repeat)
    line("ours", x, ours_res)
    line("ours (no writing)", x0, ours_ref)
    twin = load_twin()
    if twin is None:
        print(
            "bluesky/ophyd are not importable: run bench/bluesky/setup.sh first, then "
            "bench/bluesky/.venv/bin/python bench/bluesky_overhead.py",
            file=sys.stderr,
        )
        raise SystemExit(2)
    compare(twin, protocol, seeds, args.repeat, x, x0, ours_ref)


def compare(
    twin: ModuleType,
    protocol: ProtocolBase,
    seeds: list[int],
    repeat: int,
    x: float,
    x0: float,
    ours_ref: list[tuple[int, float]],
) -> None:
    """Measure Bluesky, check it did our work, print its figures and the ratios."""
    import bluesky
    import ophyd

    y, bs_res = us_per_tick(bluesky_trials(twin, protocol), seeds, False, repeat)
    y_csv, _ = us_per_tick(bluesky_trials(twin, protocol), seeds, True, repeat)
    line(
        f"bluesky (bluesky {bluesky.__version__}, ophyd {ophyd.__version__}, no subscriber)",
        y,
        bs_res,
    )
    line("bluesky (CSV subscriber)", y_csv, bs_res)
    if bs_res != ours_ref:
        diff = [(s, o, b) for s, o, b in zip(seeds, ours_ref, bs_res) if o != b]
        raise SystemExit(f"the two sides did different work: (seed, ours, bluesky) {diff[:3]}")
    print(f"same contact tick and bending on both sides in all {len(seeds)} trials: yes")
    print(f"ratio: Y/X = {y / x:.1f} (target >= 10)  [bluesky without subscriber / ours writing]")
    print(f"like for like: writing {y_csv / x:.1f}, not writing {y / x0:.1f}")


if __name__ == "__main__":
    main()
