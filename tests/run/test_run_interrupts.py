"""An interrupt at any moment of a run: exit 130, the manifest ``aborted`` with the signal named,
the valves vented; never swallowed by an ``except Exception``, never cutting a vent short.

The signal-at-every-phase harness runs ``sglab`` through :mod:`softgrip_lab.testing.signals`,
which delivers the signal at a named checkpoint of the run, inside a tick or inside a vent:
deterministically, without sleeping.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from softgrip_lab.core import interrupts
from softgrip_lab.core.errors import RunInterrupted, SglabError, VentFailed
from softgrip_lab.core.interrupts import deferred_signals
from softgrip_lab.rig.assembly import ACTIVE_RIGS, build_rig, close_open_rigs, emergency_vent
from softgrip_lab.rig.rigfile import load_rig_text

PROTOCOL = """
name: two_trials
parameters: {mu: 1}
sweep: {grid: {mu: [1, 2]}}
object: {radius_mm: 20, x_mm: 0, y_mm: 150}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 20}
  - {kind: wait_for_contact, finger: F1, timeout_s: 20, then_mu: "${mu}"}
  - {kind: wait, duration_s: 1}
measures:
  peak_N: {signal: F_N, reduce: max}
"""

HARNESS = "from softgrip_lab.testing.signals import main; main()"


def sglab_at(
    tmp_path: Path, phase: str, sig: str, nth: int = 1, extra: tuple[str, ...] = ()
) -> tuple[subprocess.CompletedProcess, Path, Path]:
    """Run the two-trial protocol with ``sig`` delivered the ``nth`` time ``phase`` is reached."""
    (tmp_path / "proto.yaml").write_text(PROTOCOL, encoding="utf-8")
    log = tmp_path / "valves.log"
    (tmp_path / "rig.yaml").write_text(
        f"name: logged\ndevices:\n  valves: {{driver: signal_valves, log: '{log}'}}\n",
        encoding="utf-8",
    )
    out = tmp_path / "run"
    argv = [
        sys.executable,
        "-c",
        HARNESS,
        phase,
        sig,
        str(nth),
        "--",
        "run",
        "proto.yaml",
        "--rig",
        "rig.yaml",
        "--out",
        str(out),
        "-q",
        *extra,
    ]
    # SIGINT restored to its default whatever ran pytest (a shell without job control ignores it)
    proc = subprocess.run(
        argv,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        stdin=subprocess.DEVNULL,
        check=False,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    return proc, out, log


def _events(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()]


def assert_vented(out: Path, log: Path) -> None:
    """Every trial that started ended with trial_end, and the valves' last command was a vent."""
    trials = sorted((out / "trials").iterdir())
    assert trials, "no trial started"
    for trial in trials:
        assert _events(trial / "events.jsonl")[-1]["event"] == "trial_end", trial
    commands = log.read_text(encoding="utf-8").splitlines()
    assert commands[-1] == "vent", commands[-5:]
    assert commands.count("vent") >= len(trials)


# phase, n-th time, a trial had started, the reports were asked for
PHASES = [
    ("startup", 1, False, False),
    ("checks", 1, False, False),
    ("run_dir", 1, False, False),
    ("trial", 2, True, False),  # between trials 0 and 1
    ("tick", 30, True, False),
    ("vent", 1, True, False),  # the vent at the end of trial 0
    ("report", 1, True, True),
    ("figure", 1, True, True),  # under the report's `except Exception`
    ("shutdown", 1, True, False),
]


@pytest.mark.parametrize(("phase", "nth", "started", "report"), PHASES, ids=[p[0] for p in PHASES])
@pytest.mark.subprocess
def test_a_signal_at_every_phase_exits_130_aborted_and_vented(
    tmp_path, phase, nth, started, report
) -> None:
    sig = {"tick": "SIGTERM", "report": "SIGTERM", "trial": "SIGHUP"}.get(phase, "SIGINT")
    proc, out, log = sglab_at(tmp_path, phase, sig, nth, () if report else ("--no-report",))
    assert proc.returncode == 130, proc.stderr
    assert "Traceback" not in proc.stderr and "Aborted!" not in proc.stderr, proc.stderr
    assert "interrupted by the operator" in proc.stderr
    if phase in ("startup", "checks"):  # before the run directory: nothing written at all
        assert not out.exists()
        return
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["status"] == "aborted", manifest
    assert manifest["signal"] == sig and "interrupted by the operator" in manifest["reason"]
    assert proc.stdout.splitlines()[-1] == str(out)
    if started:
        assert_vented(out, log)
    else:
        assert not (out / "trials").exists() or not any((out / "trials").iterdir())


@pytest.mark.subprocess
def test_a_signal_inside_the_vent_waits_for_the_vent(tmp_path) -> None:
    proc, out, log = sglab_at(tmp_path, "vent", "SIGINT", 1, ("--no-report",))
    assert proc.returncode == 130, proc.stderr
    commands = log.read_text(encoding="utf-8").splitlines()
    # the vent the signal arrived in went through, and no valve was commanded after it
    assert commands[commands.index("signal") + 1] == "vent"
    assert "duty" not in commands[commands.index("signal") :]
    end = _events(out / "trials" / "000" / "events.jsonl")[-1]
    assert end["event"] == "trial_end" and end["status"] == "completed"  # it had ended
    assert not (out / "trials" / "001").exists()  # the interrupt was honoured after the vent
    assert "DANGER" not in proc.stderr


@pytest.mark.subprocess
def test_after_the_trials_the_manifest_keeps_how_they_ended(tmp_path) -> None:
    proc, out, _ = sglab_at(tmp_path, "figure", "SIGINT")
    assert proc.returncode == 130, proc.stderr
    assert "could not draw" not in proc.stderr  # the report did not swallow it
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["trials_status"] == "completed" and manifest["trials_done"] == 2
    assert "while the reports were written" in manifest["reason"]


# -- in process: the exception, the deferral, the emergency-vent list ---------------------------


@pytest.fixture
def handlers() -> Iterator[None]:
    """sglab's handler installed for the test; the previous handlers back afterwards."""
    saved = {s: signal.getsignal(s) for s in interrupts.INTERRUPT_SIGNALS}
    interrupts.install()
    yield
    for s, h in saved.items():
        signal.signal(s, h)


def test_an_interrupt_is_no_exception() -> None:
    assert not issubclass(RunInterrupted, Exception)
    assert not issubclass(RunInterrupted, SglabError)
    with pytest.raises(RunInterrupted):
        try:
            raise RunInterrupted("interrupted by the operator (Ctrl-C)")
        except Exception:  # noqa: BLE001 - what a report or a library does
            pytest.fail("an `except Exception` swallowed the interrupt")


def test_a_signal_inside_a_deferred_block_arrives_after_it(handlers) -> None:
    done = []
    with pytest.raises(RunInterrupted, match=r"\(SIGTERM\)"):
        with deferred_signals():
            with deferred_signals():  # nested: held until the outermost ends
                signal.raise_signal(signal.SIGTERM)
                done.append("inner")
            done.append("outer")
    assert done == ["inner", "outer"]
    assert signal.getsignal(signal.SIGTERM) == interrupts.on_signal


def test_python_s_own_ctrl_c_is_deferred_too() -> None:
    saved = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        done = []
        with pytest.raises(KeyboardInterrupt), deferred_signals():
            signal.raise_signal(signal.SIGINT)
            done.append("vented")
        assert done == ["vented"]
    finally:
        signal.signal(signal.SIGINT, saved)


def test_a_vent_failure_is_not_replaced_by_the_interrupt(handlers) -> None:
    with pytest.raises(VentFailed), deferred_signals():
        signal.raise_signal(signal.SIGINT)
        raise VentFailed("venting the valves failed: serial port gone")


class _Valves:
    """Valves whose vent raises the signal first (Ctrl-C in the middle of a vent)."""

    def __init__(self, inner: Any, fail: int = 0, sig: int | None = None) -> None:
        self.inner, self.fail, self.sig, self.vented = inner, fail, sig, 0

    def vent(self) -> None:
        if self.sig is not None:
            signal.raise_signal(self.sig)
            self.sig = None
        if self.fail:
            self.fail -= 1
            raise OSError("serial port gone")
        self.inner.vent()
        self.vented += 1

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


RIG = load_rig_text("name: inproc\n", "inproc.yaml")


def test_an_interrupt_inside_the_vent_lets_it_finish(handlers) -> None:
    rig = build_rig(RIG, None, seed=0)
    rig.valves = valves = _Valves(rig.valves, sig=signal.SIGINT)
    rig.write({"F1": 60.0, "F2": 40.0})
    with pytest.raises(RunInterrupted):
        rig.close()
    assert valves.vented == 1 and rig not in ACTIVE_RIGS


def test_a_rig_stays_on_the_emergency_list_until_its_vent_succeeds() -> None:
    rig = build_rig(RIG, None, seed=0)
    rig.valves = valves = _Valves(rig.valves, fail=2)
    with pytest.raises(VentFailed):
        rig.close()
    assert rig in ACTIVE_RIGS and valves.vented == 0
    assert emergency_vent() == ["inproc: serial port gone"]  # a second Ctrl-C tries again
    assert close_open_rigs() == [] and valves.vented == 1  # the last line of defence
    assert rig not in ACTIVE_RIGS


@pytest.mark.subprocess
def test_the_handler_comes_before_the_heavy_imports() -> None:
    # main() installs it first thing; what `sglab` imports before main() runs must stay light
    code = (
        "import sys; from softgrip_lab import cli; "
        "print(sorted(m for m in ('pandas', 'numpy', 'matplotlib', 'softgrip_lab.run.runner') "
        "if m in sys.modules))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert proc.stdout.strip() == "[]"
