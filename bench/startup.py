"""Start-up time of ``sglab validate`` and ``sglab steps``, against the imports they cannot avoid.

Each command runs in a fresh interpreter (``python -c "from softgrip_lab.cli import main;
main()" ...``, what the console script does), ``--repeat`` times; the best wall time is kept (the
least disturbed by other work on the machine). The baseline is ``python -c "import pydantic,
yaml, numpy"`` timed the same way in the same run, so the ratio holds across machines. Also
prints which of python-control, scipy, matplotlib and pandas each command imported (none should).
Run it as ``python bench/startup.py`` on an idle machine; the target is 0.5 s per command.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 0.5
HEAVY = ("control", "scipy", "matplotlib", "pandas")
CLI = "import sys; from softgrip_lab.cli import main; sys.argv[0] = 'sglab'; main()"
REPORT = ("import atexit, sys; atexit.register(lambda: print('HEAVY', *sorted({m.split('.')[0] "
          f"for m in sys.modules}} & set({HEAVY!r})), file=sys.stderr)); ")
COMMANDS = {
    "baseline: import pydantic, yaml, numpy": ["-c", "import pydantic, yaml, numpy"],
    "sglab validate protocols/pullout_sweep.yaml": ["-c", CLI, "validate",
                                                    "protocols/pullout_sweep.yaml"],
    "sglab steps": ["-c", CLI, "steps"],
}


def best_wall_s(args: list[str], repeat: int) -> float:
    """The fastest of ``repeat`` runs of ``python args`` from the repository root (s)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, *args], cwd=ROOT, check=True, capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return best


def heavy_imports(args: list[str]) -> str:
    """The heavy packages the command left in sys.modules ('' when none)."""
    if args[0] != "-c" or args[1] != CLI:
        return ""
    out = subprocess.run([sys.executable, "-c", REPORT + CLI, *args[2:]], cwd=ROOT, check=True,
                         capture_output=True, text=True)
    line = next(ln for ln in out.stderr.splitlines() if ln.startswith("HEAVY"))
    return line.removeprefix("HEAVY").strip()


def main() -> None:
    """Time each command, print absolute, ratio to the baseline and the verdict."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="runs per command (best kept)")
    opts = parser.parse_args()
    times = {name: best_wall_s(args, opts.repeat) for name, args in COMMANDS.items()}
    base = next(iter(times.values()))
    print(f"python {sys.version.split()[0]}, best of {opts.repeat} runs each")
    for name, t in times.items():
        heavy = heavy_imports(COMMANDS[name])
        verdict = "" if name.startswith("baseline") else (
            f"  {'meets' if t <= TARGET_S else 'MISSES'} the {TARGET_S} s target")
        print(f"{name:45s} {t:6.3f} s  {t / base:5.2f}x baseline{verdict}"
              + (f"  imported: {heavy}" if heavy else ""))


if __name__ == "__main__":
    main()
