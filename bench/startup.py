"""Start-up time of ``sglab validate`` and ``sglab steps``, against the imports they cannot avoid.

Each command runs in a fresh interpreter (``python -c "from softgrip_lab.cli import main;
main()" ...``, what the console script does), ``--repeat`` times; the best wall time is kept (the
least disturbed by other work on the machine), and the best CPU time (user + system of the
child), which a busy machine disturbs less. The baseline is ``python -c "import pydantic,
yaml, numpy"`` timed the same way in the same run, so the ratio holds across machines. Also
prints which of python-control, scipy, matplotlib and pandas each command imported (none should).
Run it as ``python bench/startup.py`` on an idle machine; the target is 0.5 s per command.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 0.5
HEAVY = ("control", "scipy", "matplotlib", "pandas")
CLI = "import sys; from softgrip_lab.cli import main; sys.argv[0] = 'sglab'; main()"
REPORT = (
    "import atexit, sys; atexit.register(lambda: print('HEAVY', *sorted({m.split('.')[0] "
    f"for m in sys.modules}} & set({HEAVY!r})), file=sys.stderr)); "
)
COMMANDS = {
    "baseline: import pydantic, yaml, numpy": ["-c", "import pydantic, yaml, numpy"],
    "sglab validate protocols/pullout_sweep.yaml": [
        "-c",
        CLI,
        "validate",
        "protocols/pullout_sweep.yaml",
    ],
    "sglab steps": ["-c", CLI, "steps"],
}


def _child_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def best_times_s(args: list[str], repeat: int) -> tuple[float, float]:
    """The fastest wall and CPU times of ``repeat`` runs of ``python args`` (s)."""
    wall = cpu = float("inf")
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), _child_cpu_s()
        subprocess.run([sys.executable, *args], cwd=ROOT, check=True, capture_output=True)
        wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, _child_cpu_s() - c0)
    return wall, cpu


def heavy_imports(args: list[str]) -> str:
    """The heavy packages the command left in sys.modules ('' when none)."""
    if args[0] != "-c" or args[1] != CLI:
        return ""
    out = subprocess.run(
        [sys.executable, "-c", REPORT + CLI, *args[2:]],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    )
    line = next(ln for ln in out.stderr.splitlines() if ln.startswith("HEAVY"))
    return line.removeprefix("HEAVY").strip()


def main() -> None:
    """Time each command, print absolute, ratio to the baseline and the verdict."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="runs per command (best kept)")
    opts = parser.parse_args()
    times = {name: best_times_s(args, opts.repeat) for name, args in COMMANDS.items()}
    base_wall, base_cpu = next(iter(times.values()))
    print(f"python {sys.version.split()[0]}, best of {opts.repeat} runs each (wall, cpu)")
    for name, (wall, cpu) in times.items():
        heavy = heavy_imports(COMMANDS[name])
        verdict = (
            ""
            if name.startswith("baseline")
            else (f"  {'meets' if wall <= TARGET_S else 'MISSES'} the {TARGET_S} s target")
        )
        print(
            f"{name:45s} wall {wall:6.3f} s {wall / base_wall:5.2f}x, cpu {cpu:6.3f} s "
            f"{cpu / base_cpu:5.2f}x baseline{verdict}" + (f"  imported: {heavy}" if heavy else "")
        )


if __name__ == "__main__":
    main()
