"""How long ``sglab run --workers 2`` takes to exit after Ctrl-C, and its workers after kill -9.

Ctrl-C goes to the run's whole process group, as a terminal sends it, while both workers are in
the middle of a long trial; the figure is the time from the signal to the exit of ``sglab``
(median of ``--repeats``), against the same with 1 worker (the trial runs in ``sglab`` itself)
as the baseline of the same run. Then ``kill -9`` of the parent, and the time until no worker
of it is left (read from /proc). Targets: Ctrl-C within 1 s; no worker left 5 s after the kill.
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from softgrip_lab.testing.workers import PATIENT_RIG, descendants, long_trials, running

PROTOCOL = long_trials([3600, 3600, 3600, 3600])  # 8 h each (simulated): running when signalled


def _sglab() -> list[str]:
    script = Path(sys.executable).parent / "sglab"
    return (
        [str(script)]
        if script.is_file()
        else [sys.executable, "-c", "from softgrip_lab.cli import main; main()"]
    )


def _start(folder: Path, workers: int, tag: str) -> tuple[subprocess.Popen, Path]:
    out = folder / tag
    proc = subprocess.Popen(
        [
            *_sglab(),
            "run",
            str(folder / "p.yaml"),
            "--rig",
            str(folder / "rig.yaml"),
            "--out",
            str(out),
            "--workers",
            str(workers),
            "-q",
            "--no-report",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    last = out / "trials" / f"{workers - 1:03d}" / "samples.csv"  # every worker has a trial
    while not last.is_file():
        time.sleep(0.02)
    time.sleep(0.3)
    return proc, out


def ctrl_c_seconds(folder: Path, workers: int, tag: str) -> float:
    """Seconds from Ctrl-C (to the process group) to the exit of sglab."""
    proc, _ = _start(folder, workers, tag)
    sent = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate()
    took = time.monotonic() - sent
    if proc.returncode != 130 or b"Traceback" in err:
        raise SystemExit(f"unexpected end: exit {proc.returncode}\n{err.decode()}")
    return took


def orphan_seconds(folder: Path) -> float:
    """Seconds from kill -9 of the parent until none of its workers runs (60 s: gave up)."""
    proc, _ = _start(folder, 2, "killed")
    workers = descendants(proc.pid)
    sent = time.monotonic()
    proc.kill()
    proc.wait()
    while any(running(p) for p in workers) and time.monotonic() - sent < 60:
        time.sleep(0.01)
    return time.monotonic() - sent


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "p.yaml").write_text(PROTOCOL, encoding="utf-8")
        (folder / "rig.yaml").write_text(PATIENT_RIG, encoding="utf-8")
        inline = [ctrl_c_seconds(folder, 1, f"w1-{i}") for i in range(args.repeats)]
        pooled = [ctrl_c_seconds(folder, 2, f"w2-{i}") for i in range(args.repeats)]
        orphans = orphan_seconds(folder)
    one, two = statistics.median(inline), statistics.median(pooled)
    print(f"Ctrl-C to exit, 1 worker (baseline): {one:.2f} s (median of {args.repeats})")
    print(f"Ctrl-C to exit, --workers 2:         {two:.2f} s ({two / one:.2f}x the baseline)")
    print(
        f"kill -9 to no worker left:           {orphans:.2f} s"
        + ("  (workers still running after 60 s)" if orphans >= 60 else "")
    )
    print(f"load average: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
